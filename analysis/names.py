"""File-name spellings shared by the map commands and workflow/Snakefile (no dependencies, so
the workflow can import it under any Python)."""


def k_name(k: float) -> str:
    """2e5 for 200000: short, and the same in file names as in the issue's tables."""
    m, e = f"{float(k):e}".split("e")
    return f"{float(m):g}e{int(e)}"

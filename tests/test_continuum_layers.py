"""The continuum's three layers (docs/architecture.md), read from the import statements:
the engine imports nothing above it and its continuation sees F and J only; the chute family is
the one way into the discrete equations and the Newton solve; closures come from the registry."""

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "continuum"
ENGINE = {"closures", "eos", "wall_bc", "pressure_grid", "bulk_balance", "balances", "newton", "serial_fipy",
          "solver", "fast_residual", "continuation", "profile_io",
          # the closure and base law measured on particle profiles: physics, beside closures/wall_bc
          "calibrate", "calibration_fit", "calibration_file", "calibrated", "calibrated_base"}
FAMILY = {"parameters", "chute_family", "chute_branches"}
STUDIES = {"sweep", "existence_map", "grid_map", "validation", "picard_study", "cli", "plot", "calibrate_cli", "heldout",
           "closure_figure", "__main__", "__init__"}
LAYER = {**{m: 1 for m in ENGINE}, **{m: 2 for m in FAMILY}, **{m: 3 for m in STUDIES}}
# the discrete equations and the Newton solve of a chute problem: reached through the family
INSIDES = {"solve_chute", "ChuteDiscretisation", "FastDiscretisation", "make_discretisation",
           "set_scales", "assemble_solution", "state_from_profile", "initial_guess"}
INSIDES_USERS = {"chute_family", "picard_study"}   # picard_study measures the discretisation itself
REGISTRY = {"get_closure", "CLOSURES", "Closure", "ClosureDomainError", "NU_RANDOM_CLOSE",
            "CORRELATION_C_JB2010"}


def imports(module: str) -> list[tuple[str, set[str]]]:
    """(continuum module, names) of every relative import of `module`."""
    tree = ast.parse((PKG / f"{module}.py").read_text())
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:
                out.append((node.module.split(".")[0], {a.name for a in node.names}))
            else:
                out += [(a.name, set()) for a in node.names]
    return out


def test_every_module_has_a_layer():
    assert {p.stem for p in PKG.glob("*.py")} == set(LAYER)


@pytest.mark.parametrize("module", sorted(LAYER))
def test_no_module_imports_a_layer_above_its_own(module):
    for target, _ in imports(module):
        assert LAYER[target] <= LAYER[module], f"{module} (layer {LAYER[module]}) imports {target}"


def test_the_continuation_engine_sees_F_and_J_only():
    assert {t for t, _ in imports("continuation")} <= {"newton"}


@pytest.mark.parametrize("module", sorted(FAMILY | STUDIES))
def test_the_family_is_the_way_into_the_discrete_equations(module):
    for target, names in imports(module):
        if target in ("solver", "fast_residual") and module not in INSIDES_USERS:
            assert not names & INSIDES, f"{module} imports {names & INSIDES} from {target}"
        if target == "closures":
            assert names <= REGISTRY, f"{module} takes {names - REGISTRY} from closures, not the registry"

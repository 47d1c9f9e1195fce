"""The one exception type the CLI turns into a single stderr line and a non-zero exit."""


class AnalysisError(Exception):
    """Bad input or unwritable output; the message is shown to the user as is."""

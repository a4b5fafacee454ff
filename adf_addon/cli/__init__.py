"""Command line of the ADF tools (``python -m adf_addon``)."""

"""Input/output: results files, export, MCAP."""

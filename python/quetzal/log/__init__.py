"""Flight and test-stand logs: .tlog reading (tlog.py), plots (plot.py), `quetzal log plot` (cli_log.py)."""

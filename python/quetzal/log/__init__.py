"""Flight and test-stand logs: .tlog reading (tlog.py), plots (plot.py), `quetzal log plot` (quetzal.cli.log)."""

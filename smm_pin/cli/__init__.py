"""The ``smm`` command line: one module per subcommand, listed in :mod:`smm_pin.cli.main`."""

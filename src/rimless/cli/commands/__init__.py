"""One module per sub-command; see :mod:`rimless.cli.main` for the protocol."""

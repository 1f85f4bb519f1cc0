"""The ``forkful`` command line: ``main`` builds the parser from one module per command
group, and each command imports what it uses when it runs."""

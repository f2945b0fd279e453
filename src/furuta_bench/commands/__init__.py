"""The ``furuta-bench`` command line: ``cli`` is the table of subcommands; ``sweep`` and the option parsers
that only the command line uses live beside it.
"""

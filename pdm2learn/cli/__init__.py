"""The ``pdm2`` command line: a layer above the stages.

Building the parser imports only ``argparse``-level code, so ``pdm2 --help`` and
``pdm2 COMMAND --help`` answer at once; each subcommand imports the stages it
uses when it runs. One module per subcommand (or pair of related ones) adds its
parser with ``add_parsers(commands)``.
"""

from pdm2learn.cli._main import build_parser, main

__all__ = ["build_parser", "main"]

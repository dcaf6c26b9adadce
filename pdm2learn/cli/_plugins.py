"""``pdm2 plugins``: the installed methods of each stage."""

import warnings

__all__ = ["add_parsers"]


def _plugins(args):
    from pdm2learn.plugins import STAGES, describe, load_all

    if args.check:
        # Importing each plugin reports a broken one as a warning naming its package.
        warnings.simplefilter("always", RuntimeWarning)
        for stage in STAGES:
            load_all(stage)
    for stage in STAGES:
        print(f"{stage}:")
        rows = describe(stage)
        for name, target, dist in rows:
            print(f"  {name:24s} {target:48s} ({dist})")
        if not rows:
            print("  (none installed)")
    return 0


def add_parsers(commands, parents):
    """Add ``plugins`` to the ``pdm2`` subcommands (see ``_scan.add_parsers``)."""
    plugins = commands.add_parser(
        "plugins", parents=parents, help="list the installed methods per stage"
    )
    plugins.add_argument(
        "--check", action="store_true", help="import every plugin, reporting failures"
    )
    plugins.set_defaults(run=_plugins)

"""``pdm2 plugins``: the installed methods of each stage."""

import sys
import warnings

__all__ = ["add_parsers"]


def _listed(stage):
    """``describe(stage)``, and the registry's notices (a name two packages claim)."""
    from pdm2learn.plugins import describe

    with warnings.catch_warnings(record=True) as notices:
        warnings.simplefilter("always")
        rows = describe(stage)
    return rows, [str(notice.message) for notice in notices]


def _problem(stage, name):
    """Why the plugin cannot be used, or None when it loads."""
    from pdm2learn.plugins import PluginLoadError, load

    try:
        load(stage, name)
    except PluginLoadError as exc:
        return str(exc)
    return None


def _plugins(args):
    from pdm2learn.plugins import STAGES

    broken = []
    for stage in STAGES:
        print(f"{stage}:")
        rows, notices = _listed(stage)
        for name, target, dist in rows:
            problem = _problem(stage, name) if args.check else None
            mark = "  BROKEN" if problem else ""
            print(f"  {name:24s} {target:48s} ({dist}){mark}")
            if problem:
                print(f"      {problem}")
                broken.append(f"{stage}:{name}")
        if not rows:
            print("  (none installed)")
        for notice in notices:
            print(f"  note: {notice}")
    if broken:
        print(f"{args.command_parser.prog}: error: {len(broken)} plugin(s) do not "
              f"load ({', '.join(broken)}); reinstall or remove the packages "
              "named above", file=sys.stderr)  # fmt: skip
        return 1
    if args.check:
        print("every plugin loads")
    return 0


def add_parsers(commands, parents):
    """Add ``plugins`` to the ``pdm2`` subcommands (see ``_scan.add_parsers``)."""
    plugins = commands.add_parser(
        "plugins", parents=parents, help="list the installed methods per stage"
    )
    plugins.add_argument(
        "--check", action="store_true",
        help="import every plugin: mark the broken ones and exit with status 1 "
        "if there is one",
    )  # fmt: skip
    plugins.set_defaults(run=_plugins)

"""``hil scenario list | show NAME``: the built-in scenarios, and any scenario's full TOML."""

from __future__ import annotations

import argparse

from hil.cli.options import add_overrides, description


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "scenario",
        help="list the built-in scenarios or print one as TOML",
        description=description(__doc__),
    )
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    actions.add_parser("list", help="the built-in scenarios, one a line").set_defaults(
        run=list_scenarios
    )
    show = actions.add_parser(
        "show",
        help="every key of a scenario as TOML, to copy and edit (a copy takes its file's name)",
    )
    show.add_argument("name", metavar="NAME|FILE.toml")
    add_overrides(show, "override a key first (as hil run --set)")
    show.set_defaults(run=show_scenario)


def list_scenarios(args: argparse.Namespace) -> int:
    from hil.scenario.builtin import descriptions

    for name, text in descriptions().items():
        print(f"{name:12s} {text}")
    return 0


def show_scenario(args: argparse.Namespace) -> int:
    from hil.scenario.loader import load_scenario

    print(load_scenario(args.name, args.overrides).to_toml(named=False), end="")
    return 0

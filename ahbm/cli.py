"""Command line: ``ahbm <command> …``.  Every user error is one line and exit 2."""
from __future__ import annotations

import argparse
import sys

from . import __version__
from .config import ConfigError, load, scenario_names


class _Parser(argparse.ArgumentParser):
    def error(self, message):        # one line, exit 2, like every other user error
        self.exit(2, f"ahbm: error: {message}\n")


def _add_config_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE", default=None,
                   help="TOML file (or a run's summary.json) laid over the defaults (default: none)")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="sets",
                   help="override one key, e.g. controller.elbow.Kp=0.5; repeatable (default: none)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="ahbm", description=__doc__.split("\n")[0],
                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--version", action="version", version=f"ahbm {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("config", help="print a scenario's complete resolved configuration as TOML",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("scenario", choices=scenario_names())
    _add_config_options(p)
    return parser


def cmd_config(args) -> int:
    cfg = load(args.scenario, args.config, args.sets)
    for w in cfg.warnings:
        print(f"ahbm: warning: {w}", file=sys.stderr)
    sys.stdout.write(cfg.to_toml())
    return 0


COMMANDS = {"config": cmd_config}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except ConfigError as e:
        print(f"ahbm: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

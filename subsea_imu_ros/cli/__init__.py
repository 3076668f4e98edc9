"""``subsea-imu``: the offline command line over the core.

Each subcommand is a module of this package exposing ``HELP`` (one line), ``EXAMPLE`` (a usage
example shown in its ``--help``), ``add_arguments(parser)`` and ``run(args) -> int``.  Register it in
``COMMANDS``.  Heavy imports belong inside ``run`` so that ``--help`` stays fast.

Errors: a :class:`~subsea_imu_ros.core.errors.SubseaImuError` prints ``error: <reason>`` on one line
and exits with its ``exit_code`` (1 data, 2 usage); argparse usage errors exit 2 the same way.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .. import __version__
from ..core.errors import SubseaImuError

# subcommand name -> module (relative to this package)
COMMANDS: dict[str, str] = {
    "import": "import_csv",
    "info": "info",
}


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors: ``error: <reason>`` on stderr, exit 2."""

    def error(self, message: str):
        sys.stderr.write(f"error: {self.prog}: {message} (see --help)\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="subsea-imu",
        description="Offline processing of low-cost IMU recordings from sub-sea launches.",
        epilog="Run 'subsea-imu COMMAND --help' for a command's options and an example.",
    )
    parser.add_argument("--version", action="version", version=f"subsea-imu {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(f".{module_name}", __name__)
        p = sub.add_parser(
            name,
            help=module.HELP,
            description=module.HELP,
            epilog=f"example:\n  {module.EXAMPLE}",
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except SubseaImuError as err:
        sys.stderr.write(f"error: {err}\n")
        return err.exit_code
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

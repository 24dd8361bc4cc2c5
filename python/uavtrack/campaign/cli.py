"""``uavtrack campaign``: the subcommand's parser and handler (one line on stderr for every
error, with the exit codes of :mod:`uavtrack._io`)."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

from uavtrack._io import (
    EXIT_INTERRUPTED,
    EXIT_IO,
    EXIT_MISSING_EXTRA,
    EXIT_OK,
    EXIT_USAGE,
    OutputPathError,
)
from uavtrack.campaign.config import Campaign
from uavtrack.campaign.distributions import CampaignError
from uavtrack.campaign.run import CampaignInterrupted, require_pandas, run_campaign

_EPILOG = f"""exit codes: {EXIT_OK} done; {EXIT_USAGE} invalid campaign or arguments (nothing ran);
{EXIT_IO} the campaign file cannot be read or DIR cannot be written, or another campaign holds
DIR's lock; {EXIT_MISSING_EXTRA} the campaign extra is missing (pip install "uavtrack[campaign]");
{EXIT_INTERRUPTED} interrupted (finished chunks are kept: run again with --resume)."""


def add_cli_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``campaign`` subcommand to an argparse ``subparsers`` object; its handler is
    :func:`run_cli`."""
    p = subparsers.add_parser(
        "campaign",
        help="run a Monte Carlo campaign (controllers compared under sampled uncertainty) and its report",
        description="Run the campaign described in CONFIG.toml; write the per-run table, the figures "
        "and DIR/report.md to DIR. DIR holds a manifest of the finished chunks and a lock while a "
        "campaign runs in it.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("config", metavar="CONFIG.toml", help="campaign description (see uavtrack.campaign)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="C++ threads per chunk (default: every core locally, 1 per Dask task)",
    )
    p.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="run the chunks on this Dask scheduler"
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the campaign in DIR: check every chunk against the manifest, run the missing and failed ones",
    )
    p.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bar (there is none when stderr is not a terminal)",
    )
    return p


def _error(message: str, code: int) -> int:
    print(f"uavtrack: error: {message}", file=sys.stderr)
    return code


def _warn(message: str) -> None:
    print(f"uavtrack: {message}", file=sys.stderr)


def _missing_extra(args: argparse.Namespace) -> str | None:
    """What is missing for this command, or None."""
    try:
        require_pandas()
    except ImportError as exc:
        return str(exc)
    if args.scheduler is not None:
        try:
            import distributed  # noqa: F401
        except ImportError:
            return 'a Dask scheduler needs dask.distributed, which is not installed: pip install "uavtrack[campaign]"'
    return None


def _interrupted(exc: KeyboardInterrupt, args: argparse.Namespace) -> int:
    resume = f"uavtrack campaign {shlex.quote(args.config)} --out {shlex.quote(args.out)} --resume"
    if isinstance(exc, CampaignInterrupted):
        kept = f"{exc.kept} of {exc.total} chunks are kept in {args.out}"
    else:
        kept = f"the chunks finished are kept in {args.out}"
    print(f"uavtrack: interrupted: {kept}; resume with: {resume}", file=sys.stderr)
    return EXIT_INTERRUPTED


def run_cli(args: argparse.Namespace) -> int:
    """Handler of ``uavtrack campaign``: run, write the table and the report. Returns one of
    the exit codes of :mod:`uavtrack._io` (see the subcommand's ``--help``)."""
    try:
        if args.workers is not None and args.workers < 0:
            return _error(f"--workers must be >= 0, got {args.workers}", EXIT_USAGE)
        campaign = Campaign.from_toml(args.config)  # needs no extra: a bad file is said first
        missing = _missing_extra(args)
        if missing is not None:
            return _error(missing, EXIT_MISSING_EXTRA)
        from uavtrack.campaign.report import headline, write_report

        written: list[Path] = []
        table = run_campaign(
            campaign,
            args.out,
            threads=args.workers,
            client=args.scheduler,
            resume=args.resume,
            progress=not args.no_progress and sys.stderr.isatty(),
            log=_warn,
            finish=lambda table: written.extend(write_report(table, args.out, campaign)),
        )
    except KeyboardInterrupt as exc:
        return _interrupted(exc, args)
    except CampaignError as exc:
        return _error(str(exc), EXIT_USAGE)
    except OutputPathError as exc:
        return _error(str(exc), EXIT_IO)
    except OSError as exc:  # the campaign file cannot be read, a scheduler cannot be reached
        return _error(f"{exc.filename}: {exc.strerror or exc}" if exc.filename else str(exc), EXIT_IO)
    print(headline(table))
    out = Path(args.out)
    for name in (f"results.{f}" for f in campaign.formats):
        print(f"wrote {out / name}")
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK

"""``quad-vtol inspect RUN.mcap`` and ``quad-vtol recover RUN.mcap --out FIXED.mcap``.

Thin: parse, call :mod:`quad_vtol.log.inspect` / :mod:`quad_vtol.log.recover`, print.
``inspect`` exits 0 for any readable MCAP file, finished or not (the report says which); a
file that is not MCAP, or missing, exits 2.
"""

from __future__ import annotations

import argparse

from quad_vtol.paths import Replaceable


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``inspect`` and ``recover`` subcommands."""
    from quad_vtol.cli.main import add_debug_flag

    inspect = sub.add_parser("inspect", help="topics, message counts, duration, status and "
                             "metrics of a run log (finished or not)")
    inspect.add_argument("log", help="MCAP run log (or a killed run's RUN.mcap.partial)")
    add_debug_flag(inspect)
    inspect.set_defaults(func=cmd_inspect)

    recover = sub.add_parser("recover", help="a finished copy of an unfinished (killed) run "
                             "log, with every complete record")
    recover.add_argument("log", help="MCAP run log, usually a killed run's RUN.mcap.partial")
    recover.add_argument("--out", required=True, help="MCAP file to write")
    add_debug_flag(recover)
    recover.set_defaults(func=cmd_recover)


def cmd_inspect(args: argparse.Namespace) -> int:
    from quad_vtol.cli.main import EXIT_OK
    from quad_vtol.log.inspect import format_info, inspect_log

    print(format_info(inspect_log(args.log)))
    return EXIT_OK


#: What ``recover --out`` may replace: only an empty file. Its copy is a fragment of a run,
#: so it never replaces a log (an earlier finished run, or an earlier copy: a new path keeps
#: both).
RECOVER_OUTPUT = Replaceable("an empty file (a recovered copy never replaces a log)",
                             lambda head: False)


def cmd_recover(args: argparse.Namespace) -> int:
    from quad_vtol.cli.main import EXIT_OK
    from quad_vtol.log.recover import recover_log
    from quad_vtol.paths import check_output_file

    check_output_file(args.out, inputs=[args.log],  # recover_log creates the folders
                      replaces=RECOVER_OUTPUT)
    result = recover_log(args.log, args.out)
    if result.source_complete:
        state = "was already finished; copied"
    else:
        state = f"was unfinished ({result.stop_reason})"
    added = "; added /run/summary (status interrupted)" if result.summary_added else ""
    lost = result.messages_lost
    skipped = (f"; skipped {len(result.damaged)} damaged chunk(s) or record(s); "
               f"{'an unknown number of' if lost is None else lost} messages lost"
               if result.damaged or result.orphaned else "")
    print(f"{result.source} {state}: {result.messages} messages up to "
          f"{result.last_time_ns / 1e9:.3f} s{added}{skipped} -> {result.out}")
    for chunk in result.damaged:
        print(f"  lost: {chunk.describe()}")
    if result.orphaned:
        print(f"  lost: {result.orphaned} messages of a channel whose Channel record was "
              "damaged (declared nowhere else in the file)")
    return EXIT_OK

"""Each controller's best outer-loop bandwidth, from a flown scenarios/suites/outer_loop_scan.toml.

    quad-vtol benchmark scenarios/suites/outer_loop_scan.toml --out runs/outer_loop_scan
    python benchmarks/outer_loop_scan.py runs/outer_loop_scan

The scan's controllers are named ``<kind>_w<w>``: the kind with its outer loop (s + w)^2 (the
suite file says how each kind's gains give it). For each kind this prints, per w, the failed
runs over all tasks and the geometric mean over the tasks of the mean position RMSE (m, over
the runs that did not fail) relative to the same kind at w = 4 (every kind's default), with
each task's ratio. The tasks scored are those where the kind at w = 4 has a run that did not
fail (so every w of a kind is scored on the same tasks); a w whose every run fails on one of
them scores infinity.

The pick: the w with the lowest geometric mean among those that fail no more runs than the
kind at w = 4. Its gains (read from the suite file) are printed as the [controllers] table of
scenarios/suites/best_outer_loops.toml.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
import tomllib
from collections import defaultdict
from pathlib import Path

NAME = re.compile(r"^(?P<kind>[a-z0-9]+)_w(?P<w>[0-9.]+)$")
#: Every kind's default outer loop, (s + 4)^2 (docs/controllers.md).
DEFAULT_W = 4.0


def read_scorecard(folder: Path) -> dict[str, dict[float, dict[str, tuple[float, int]]]]:
    """kind -> w -> task -> (mean position RMSE m, NaN where every run failed; failures)."""
    table: dict[str, dict[float, dict[str, tuple[float, int]]]] = defaultdict(
        lambda: defaultdict(dict))
    with open(folder / "scorecard.csv", newline="") as fh:
        for row in csv.DictReader(fh):
            match = NAME.match(row["controller"])
            if match is None:
                continue
            table[match["kind"]][float(match["w"])][row["task"]] = (
                float(row["rmse_mean_m"]), int(row["failures"]))
    return table


def score(by_w: dict[float, dict[str, tuple[float, int]]]
          ) -> tuple[list[str], dict[float, tuple[int, float, list[float]]]]:
    """The tasks scored (w = 4 has a finite mean there) and, per w: (failures over every
    task, geometric mean of the RMSE ratio to w = 4 over the scored tasks, infinite where w
    fails every run of one, the per-task ratios)."""
    base = by_w[DEFAULT_W]
    tasks = sorted(base)
    scored = [t for t in tasks if math.isfinite(base[t][0])]
    out = {}
    for w, cells in sorted(by_w.items()):
        ratios = [cells[t][0] / base[t][0] for t in scored]
        finite = all(math.isfinite(r) for r in ratios)
        geo = (math.exp(sum(math.log(r) for r in ratios) / len(ratios)) if finite and ratios
               else math.inf)
        out[w] = (sum(cells[t][1] for t in tasks), geo, ratios)
    return scored, out


def pick(scores: dict[float, tuple[int, float, list[float]]]) -> float:
    """The w of lowest geometric mean among those failing no more runs than w = 4 (w = 4
    itself where no w has a finite score: the kind fails every run of every task there)."""
    allowed = [w for w, (fails, geo, _) in scores.items()
               if fails <= scores[DEFAULT_W][0] and math.isfinite(geo)]
    return min(allowed, key=lambda w: scores[w][1], default=DEFAULT_W)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="the scan's benchmark output folder")
    args = parser.parse_args(argv)
    suite_path = Path(json.loads((args.folder / "benchmark.json").read_text())["suite"])
    controllers = tomllib.loads(suite_path.read_text())["controllers"]
    table = read_scorecard(args.folder)
    chosen = {}
    for kind, by_w in table.items():
        scored, scores = score(by_w)
        best = pick(scores)
        chosen[kind] = best
        print(f"{kind}: scored on {len(scored)} tasks ({', '.join(scored)})")
        for w, (fails, geo, ratios) in scores.items():
            mark = "  <- pick" if w == best else ""
            cells = " ".join(f"{r:.3f}" for r in ratios)
            print(f"  w {w:g}: failures {fails:3d}  geo-mean RMSE / w4 {geo:.3f}  [{cells}]{mark}")
    print()
    for kind, w in chosen.items():
        name = f"{kind}_w{w:g}"
        gains = controllers[name]["gains"]
        text = ", ".join(f"{key} = {value!r}" for key, value in gains.items())
        print(f'[controllers.{name}]\nkind = "{kind}"\n'
              f'description = "{controllers[name]["description"]}"\ngains = {{ {text} }}\n')
    return 0


if __name__ == "__main__":
    sys.exit(main())

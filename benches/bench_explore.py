"""Explorer responsiveness, without a browser.

* one update while dragging: :func:`dampedra.explore.compute_frame` at the dragging
  resolution (region map with both MRR masks, solve, the curve L, both MRR boundaries,
  isochrones), median and worst of repeated runs, for the paper's three cases;
* the same update including the page's Bokeh models (``Explorer.update`` on a bare
  document: the data the server sends), when Bokeh is installed;
* the fine map drawn once the state stops changing (``compute_frame`` at the fine
  resolution, and the page update around it).

Run:  python benches/bench_explore.py [--repeat 20]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import dampedra
from dampedra.explore import DRAG_RESOLUTION, FINE_RESOLUTION, compute_frame, default_extent

TARGET_UPDATE = 0.100
TARGET_FINE = 1.0


def timed(fn, repeat):
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out), max(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=20, help="runs per measurement (default 20)")
    args = ap.parse_args()
    try:
        from bokeh.document import Document

        from dampedra.explore.app import Explorer
    except ImportError:
        Explorer = None
    print(f"{os.cpu_count()} cores; dragging resolution {DRAG_RESOLUTION} cells per side, fine {FINE_RESOLUTION}")
    print(f"{'':52s}{'median':>10s}{'worst':>10s}{'target':>10s}")
    worst_update = worst_fine = 0.0
    for case in (1, 2, 3):
        game = dampedra.Game.paper_case(case)
        ext = default_extent(game)
        compute_frame(game, ext, DRAG_RESOLUTION)  # warm-up
        rows = [
            ("update (map, solve, curves)", lambda: compute_frame(game, ext, DRAG_RESOLUTION), args.repeat,
             TARGET_UPDATE),
            ("fine map update", lambda: compute_frame(game, ext, FINE_RESOLUTION), max(3, args.repeat // 4),
             TARGET_FINE),
        ]
        if Explorer is not None:
            ex = Explorer(Document(), game)
            rows.insert(1, ("update with the page's Bokeh models", lambda: ex.update(fine=False), args.repeat,
                            TARGET_UPDATE))
            rows.append(("fine update with the page's Bokeh models", lambda: ex.update(fine=True),
                         max(3, args.repeat // 4), TARGET_FINE))
        for name, fn, rep, target in rows:
            med, worst = timed(fn, rep)
            if target == TARGET_UPDATE:
                worst_update = max(worst_update, med)
            else:
                worst_fine = max(worst_fine, med)
            label = f"case {case}: {name} [ms]"
            print(f"{label:52s}{1000 * med:10.1f}{1000 * worst:10.1f}{'<= ' + format(1000 * target, '.0f'):>10s}")
    ok = worst_update <= TARGET_UPDATE and worst_fine <= TARGET_FINE
    print(f"slowest median: update {1000 * worst_update:.1f} ms (target {1000 * TARGET_UPDATE:.0f}), "
          f"fine {1000 * worst_fine:.1f} ms (target {1000 * TARGET_FINE:.0f}): {'met' if ok else 'NOT met'}")


if __name__ == "__main__":
    main()

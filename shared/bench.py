"""make bench: runs services' benchmarks, prints a table, merges the figures into build/bench.json.

python -m shared.bench [SERVICE ...]   (no names: every services/<name>/bench.py)
A benchmark module has `run() -> list[Metric]`. build/bench.json is one flat object of metric name →
number, merged across runs so one service's figures can be refreshed alone.
"""

from __future__ import annotations

import importlib
import json
import statistics
import sys
from dataclasses import dataclass

from shared.config import REPO_ROOT

BENCH_JSON = REPO_ROOT / "build" / "bench.json"


@dataclass(frozen=True)
class Metric:
    name: str
    value: float
    unit: str = ""
    target: str = ""  # e.g. "<= 10": shown beside the figure; benchmarks never fail on it

    def meets_target(self) -> bool | None:
        if not self.target:
            return None
        op, bound = self.target.split()
        return self.value <= float(bound) if op == "<=" else self.value >= float(bound)


def percentile(values: list[float], q: float) -> float:
    """q in (0, 100); linear interpolation between order statistics."""
    return statistics.quantiles(values, n=1000, method="inclusive")[round(q * 10) - 1]


ALIASES = {"robot": "sim_robot", "e2e": "playback"}  # bench-robot runs against the simulator; bench-e2e is the loop


def discover() -> list[str]:
    return sorted(p.parent.name for p in (REPO_ROOT / "services").glob("*/bench.py"))


def table(metrics: list[Metric]) -> str:
    rows = [("metric", "value", "unit", "target", "")]
    for m in metrics:
        ok = m.meets_target()
        rows.append((m.name, f"{m.value:.3f}", m.unit, m.target, "" if ok is None else ("ok" if ok else "MISSED")))
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    return "\n".join("  ".join(cell.ljust(w) for cell, w in zip(r, widths)).rstrip() for r in rows)


def merge_into_json(metrics: list[Metric]) -> dict[str, float]:
    BENCH_JSON.parent.mkdir(parents=True, exist_ok=True)
    merged = json.loads(BENCH_JSON.read_text()) if BENCH_JSON.exists() else {}
    merged.update({m.name: m.value for m in metrics})
    tmp = BENCH_JSON.with_suffix(".tmp")
    tmp.write_text(json.dumps(dict(sorted(merged.items())), indent=2) + "\n")
    tmp.replace(BENCH_JSON)
    return merged


def main(argv: list[str]) -> int:
    names = [ALIASES.get(n, n) for n in argv] or discover()
    unknown = [n for n in names if n not in discover()]
    if unknown:
        print(f"bench: no benchmark for {', '.join(unknown)} (have: {', '.join(discover())})", file=sys.stderr)
        return 2
    metrics: list[Metric] = []
    for name in names:
        print(f"bench: {name} ...", flush=True)
        metrics += importlib.import_module(f"services.{name}.bench").run()
    print(table(metrics))
    merge_into_json(metrics)
    print(f"bench: written to {BENCH_JSON.relative_to(REPO_ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

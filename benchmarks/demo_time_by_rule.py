"""Where a Snakemake run's minutes went, by rule, from its log.

    time make demo                      # then:
    .venv/bin/python benchmarks/demo_time_by_rule.py [.snakemake/log/<newest>.snakemake.log]

Reads the job start and "Finished jobid" lines (each preceded by its
timestamp) and prints, per rule, the number of jobs, their summed job time
(job-seconds: with 2 cores, up to twice the wall-clock) and the span from the
rule's first start to its last finish; then the run's wall-clock.
"""

from __future__ import annotations

import re
import sys
from collections import defaultdict
from datetime import datetime
from pathlib import Path

STAMP = re.compile(r"^\[(\w{3} \w{3} +\d+ \d\d:\d\d:\d\d \d{4})\]$")
START = re.compile(r"^(?:local)?rule (\w+):$")
JOBID = re.compile(r"^\s+jobid: (\d+)$")
DONE = re.compile(r"^Finished jobid: (\d+) \(Rule: (\w+)\)$")


def main() -> None:
    if len(sys.argv) > 1:
        path = Path(sys.argv[1])
    else:
        path = max(Path(".snakemake/log").glob("*.snakemake.log"), key=lambda p: p.stat().st_mtime)
    now = None
    pending_rule = None
    started: dict[str, tuple[str, datetime]] = {}
    spans: dict[str, list[datetime]] = defaultdict(list)
    job_s: dict[str, float] = defaultdict(float)
    jobs: dict[str, int] = defaultdict(int)
    first = last = None
    for line in path.read_text().splitlines():
        if m := STAMP.match(line):
            now = datetime.strptime(m.group(1), "%a %b %d %H:%M:%S %Y")
            first = first or now
            last = now
        elif m := START.match(line):
            pending_rule = m.group(1)
        elif (m := JOBID.match(line)) and pending_rule and now:
            started[m.group(1)] = (pending_rule, now)
            pending_rule = None
        elif (m := DONE.match(line)) and now and m.group(1) in started:
            rule, t0 = started.pop(m.group(1))
            job_s[rule] += (now - t0).total_seconds()
            jobs[rule] += 1
            spans[rule] += [t0, now]
    print(f"{path}")
    print(f"{'rule':<24}{'jobs':>6}{'job-s':>9}{'span s':>9}")
    for rule in sorted(job_s, key=job_s.get, reverse=True):
        span = (max(spans[rule]) - min(spans[rule])).total_seconds()
        print(f"{rule:<24}{jobs[rule]:>6}{job_s[rule]:>9.0f}{span:>9.0f}")
    if first and last:
        print(f"{'wall-clock':<24}{'':>6}{sum(job_s.values()):>9.0f}{(last - first).total_seconds():>9.0f}")


if __name__ == "__main__":
    main()

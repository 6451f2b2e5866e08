"""Peak memory and time of every Snakemake job of a run, by rule (issue 12's paper-scale run).

    .venv/bin/python benchmarks/monitor_jobs.py --out jobs.tsv &      # before the run
    .venv/bin/snakemake --cores 2 --directory RUN --configfile CONFIG
    kill %1                                                           # writes jobs.tsv

Every ``--every`` seconds it lists the processes running a rule script (``.snakemake/scripts/
tmp*.<script>.py`` in their command line, as Snakemake starts them) and keeps, per process, the
script's name, its working directory (the run's), the first and last time it was seen, its
largest resident set size (RSS) and its CPU time (psutil, installed with snakemake); on SIGTERM
or SIGINT it writes one row a job.
Jobs shorter than the sampling interval can be missed: the table says how many jobs of each rule
it saw.
"""

from __future__ import annotations

import argparse
import re
import signal
import sys
import time

import psutil

SCRIPT = re.compile(r"\.snakemake/scripts/tmp[^/ ]*?\.(\w+)\.py")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True)
    parser.add_argument("--every", type=float, default=0.2)
    args = parser.parse_args()
    jobs = {}

    def write(*_):
        with open(args.out, "w") as f:
            f.write("pid\tscript\tdirectory\tstart\tend\tpeak_rss_mb\tcpu_s\n")
            for pid, j in sorted(jobs.items(), key=lambda kv: kv[1]["start"]):
                f.write(
                    f"{pid}\t{j['script']}\t{j['cwd']}\t{j['start']:.2f}\t{j['end']:.2f}\t"
                    f"{j['rss'] / 2**20:.1f}\t{j['cpu']:.2f}\n"
                )
        sys.exit(0)

    signal.signal(signal.SIGTERM, write)
    signal.signal(signal.SIGINT, write)
    while True:
        now = time.time()
        for proc in psutil.process_iter(["pid", "cmdline"]):
            match = SCRIPT.search(" ".join(proc.info["cmdline"] or []))
            if not match:
                continue
            try:
                rss, cwd = proc.memory_info().rss, proc.cwd()
                cpu = sum(proc.cpu_times()[:2])
            except psutil.Error:
                continue
            job = jobs.setdefault(
                proc.info["pid"],
                {"script": match.group(1), "cwd": cwd, "start": now, "rss": 0, "cpu": 0.0},
            )
            job["end"], job["rss"], job["cpu"] = now, max(job["rss"], rss), max(job["cpu"], cpu)
        time.sleep(args.every)


if __name__ == "__main__":
    main()

"""Check a SLURM run against a local run of the same workflow (.ci/slurm_test.sh).

    python tests/slurm/compare.py LOCAL_DIR SLURM_DIR

1. Both runs wrote the same files under results/ (logs and benchmarks aside).
2. Every array of every .npz is equal within floating-point noise (rtol 1e-6, atol 1e-9), every
   .tsv equal (numbers within the same tolerance), every other file the same bytes except
   figures (PNG: same size in pixels).
3. Every job that the SLURM run's main log lists as a rule (not a localrule) ran inside a SLURM
   job: its rule and wildcards appear in a log under .snakemake/slurm_logs whose SLURM job id
   the controller reports COMPLETED (`scontrol show job`), and every job the main log says was
   submitted is one of those.
Prints a summary and exits non-zero on the first mismatch.
"""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from PIL import Image

SKIP = ("logs", "benchmarks")
RTOL, ATOL = 1e-6, 1e-9


def result_files(root):
    base = root / "results"
    return {
        p.relative_to(base)
        for p in base.rglob("*")
        if p.is_file() and p.relative_to(base).parts[0] not in SKIP
    }


def same_npz(a, b):
    with np.load(a, allow_pickle=False) as x, np.load(b, allow_pickle=False) as y:
        if sorted(x.files) != sorted(y.files):
            return f"keys {sorted(x.files)} != {sorted(y.files)}"
        for key in x.files:
            u, v = x[key], y[key]
            if u.shape != v.shape or u.dtype != v.dtype:
                return f"{key}: {u.shape} {u.dtype} != {v.shape} {v.dtype}"
            if u.dtype.kind in "fc":
                if not np.allclose(u, v, rtol=RTOL, atol=ATOL, equal_nan=True):
                    return f"{key}: max difference {np.nanmax(np.abs(u - v)):.3g}"
            elif not np.array_equal(u, v):
                return f"{key}: differs"
    return None


def same_tsv(a, b):
    x, y = pd.read_csv(a, sep="\t"), pd.read_csv(b, sep="\t")
    if list(x.columns) != list(y.columns) or len(x) != len(y):
        return "columns or rows differ"
    for col in x.columns:
        if x[col].dtype.kind in "fi" and y[col].dtype.kind in "fi":
            if not np.allclose(x[col], y[col], rtol=RTOL, atol=ATOL, equal_nan=True):
                return f"column {col} differs"
        elif not x[col].astype(str).equals(y[col].astype(str)):
            return f"column {col} differs"
    return None


def same_file(a, b):
    if a.suffix == ".npz":
        return same_npz(a, b)
    if a.suffix == ".tsv":
        return same_tsv(a, b)
    if a.suffix == ".png" and "figures" in a.parts:
        with Image.open(a) as x, Image.open(b) as y:
            return None if x.size == y.size else f"size {x.size} != {y.size}"
    return None if a.read_bytes() == b.read_bytes() else "bytes differ"


def job_keys(text, kinds):
    """(rule, wildcards) of every job block of the given kinds in a Snakemake log.

    A block starts with a line `rule NAME:` (also `localrule`, `checkpoint`, indented inside a
    group job's listing) and may carry a `wildcards:` line before the next block.
    """
    header = re.compile(r"^\s*(localrule|localcheckpoint|rule|checkpoint) (\w+):\s*$")
    keys, current = [], None
    for line in text.splitlines():
        head = header.match(line)
        if head:
            if current:
                keys.append(current)
            current = (head.group(2), "") if head.group(1) in kinds else None
        elif current and line.strip().startswith("wildcards:"):
            current = (current[0], line.split("wildcards:", 1)[1].strip())
    if current:
        keys.append(current)
    return keys


def completed_slurm_jobs():
    out = subprocess.run(
        ["scontrol", "show", "job", "-o"], capture_output=True, text=True, check=True
    ).stdout
    return {m.group(1): m.group(2) for m in re.finditer(r"JobId=(\d+) .*?JobState=(\w+)", out)}


def main(local, slurm):
    local, slurm = Path(local), Path(slurm)
    files = result_files(local)
    if files != result_files(slurm):
        sys.exit(f"FAIL: result files differ: {sorted(files ^ result_files(slurm))}")
    for rel in sorted(files):
        problem = same_file(local / "results" / rel, slurm / "results" / rel)
        if problem:
            sys.exit(f"FAIL: results/{rel}: {problem}")
    print(f"slurm test: {len(files)} result files equal to the local run's")

    logs = sorted((slurm / ".snakemake" / "log").glob("*.snakemake.log"))
    main_log = logs[-1].read_text()
    remote = set(job_keys(main_log, ("rule", "checkpoint")))
    local_jobs = set(job_keys(main_log, ("localrule", "localcheckpoint")))
    submitted = set(re.findall(r"has been submitted with SLURM jobid (\d+)", main_log))
    states = completed_slurm_jobs()
    inside = set()
    for log in (slurm / ".snakemake" / "slurm_logs").rglob("*.log"):
        jobid = log.stem
        if states.get(jobid) != "COMPLETED":
            sys.exit(f"FAIL: {log}: SLURM job {jobid} is {states.get(jobid)}, not COMPLETED")
        inside |= set(job_keys(log.read_text(), ("rule", "checkpoint")))
        submitted.discard(jobid)
    if submitted:
        sys.exit(f"FAIL: SLURM jobs {sorted(submitted)} were submitted but left no log")
    remote.discard(("all", ""))  # the target rule runs nothing
    missing = remote - inside
    if missing or not remote:
        sys.exit(f"FAIL: jobs not run inside SLURM: {sorted(missing)}")
    n_sbatch = len(re.findall(r"has been submitted with SLURM jobid", main_log))
    print(
        f"slurm test: {len(remote)} jobs ran inside {n_sbatch} SLURM jobs (all COMPLETED), "
        f"{len(local_jobs)} local jobs on the submitting host"
    )


if __name__ == "__main__":
    main(*sys.argv[1:])

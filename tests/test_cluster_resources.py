"""Cluster resources (issue 12): what a job asks an executor for grows with its work.

Groups and localrules take effect only under a cluster executor: .ci/slurm_test.sh checks them
on a real SLURM cluster. These dry runs check the requests.
"""

import re

import pytest
from conftest import BUTTERFLIES
from test_workflow import snakemake, write_scenario

pytestmark = pytest.mark.workflow

CONFIG = """
resolution: {low: 50000, high: 50000}
cluster: {n_clusters: 1, min_cluster_size: 4}
"""


def dry_run(workdir, n):
    rows = [(f"b{k}", BUTTERFLIES / f"butterfly-{k}.gif") for k in range(1, n + 1)]
    write_scenario(workdir, rows, CONFIG)
    return snakemake(workdir, "-n", "--forceall").stdout


def resources(text, rule):
    """{resource: value} of the first job of `rule` in a dry run's listing."""
    block = re.search(rf"(?:local)?(?:rule|checkpoint) {rule}:\n(.*?)\n\n", text, re.S).group(1)
    line = re.search(r"resources: (.*)", block).group(1)
    return dict(kv.split("=", 1) for kv in line.split(", "))


def test_rpca_memory_grows_with_the_samples(tmp_path):
    small, large = dry_run(tmp_path / "small", 4), dry_run(tmp_path / "large", 8)
    mem = [int(resources(text, "restore_rough")["mem_mb"]) for text in (small, large)]
    # restore_rough peaks at 7 x D (masked RPCA's 4.2 x D and the job's own copies), asked for
    # with 1.5x headroom; D: 8 bytes x 2 x 50,000 rows per sample, 4 samples more. (refine,
    # after the cluster checkpoint, is not in a dry run's listing.)
    assert abs(mem[1] - mem[0] - 1.5 * 7.0 * 8 * 2 * 50000 * 4 / 2**20) <= 1
    # choose_template reads the normalized samples: its request waits for their sizes.
    assert resources(large, "choose_template")["mem_mb"] == "<TBD>"
    # A scan's rules ask for its file size, not a constant.
    assert int(resources(large, "normalize")["mem_mb"]) < 1000

"""The worker process that runs core for Blender's interactive runs (no Blender needed)."""

import os
import signal
import time

import numpy as np
import pytest

from axisym_addon import jobs
from devtools import synthetic


@pytest.fixture(scope="module")
def pot():
    rng = np.random.default_rng(5)
    return synthetic.break_pot(synthetic.make_pot("jar", rng=rng, n_vertices=3000), size=0.2,
                               rng=rng)


def detect_job(pot, **detect):
    return jobs.ProcessJob("detect", {"V0": pot.V, "F0": pot.F},
                           {"count": 1, "names": ["jar"], "detect": {"rng": 0, **detect}})


def test_the_worker_finds_the_axis_and_streams_progress(pot):
    job = detect_job(pot).start()
    messages = set()
    deadline = time.monotonic() + 120
    while not job.done and time.monotonic() < deadline:
        messages.add(job.message)
        time.sleep(0.01)
    meta, arrays = job.outcome()
    entry = meta["scans"][0]
    from core.axis import Axis

    assert entry["found"] and Axis(entry["direction"], entry["point"]).angle_to(pot.axis) < 2.0
    assert arrays["support0"].shape == (len(pot.V),)
    assert len(messages - {"starting"}) >= 3, messages
    folder = job._folder
    job.close()
    assert not folder.exists()  # the temporary folder is gone


def test_cancel_stops_the_worker_at_once(pot):
    job = detect_job(pot).start()
    time.sleep(0.5)  # inside core by now
    start = time.perf_counter()
    job.cancel()
    assert time.perf_counter() - start < 0.5
    assert job._process.poll() is not None
    with pytest.raises(jobs.Cancelled):
        job.outcome()


def test_refused_input_is_cores_message(pot):
    job = jobs.ProcessJob("support", {"V": pot.V, "F": pot.F},
                          {"axis_direction": [0, 0, 0], "axis_point": [0, 0, 0],
                           "support_lambda": 0.01, "support_measure": "coverage",
                           "support_threshold": 0.5}).start()
    assert job.wait(60)
    with pytest.raises(ValueError, match="non-zero direction"):
        job.outcome()


def test_a_crashed_worker_is_an_error_not_a_result(pot):
    job = detect_job(pot).start()
    time.sleep(0.3)
    os.kill(job._process.pid, signal.SIGKILL)  # as a segfault in native code would end it
    assert job.wait(10)
    with pytest.raises(jobs.JobError, match="crashed"):
        job.outcome()


def test_a_bug_in_the_worker_is_a_one_line_error(pot):
    job = jobs.ProcessJob("detect", {"V0": pot.V}, {"count": 1, "names": ["x"],
                                                     "detect": {}}).start()
    assert job.wait(60)
    with pytest.raises(jobs.JobError, match="KeyError: 'F0'"):
        job.outcome()

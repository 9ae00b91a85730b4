"""mocon.distribute: files through the object store, eval cases and prior-data shards on a local Ray."""

import json
import os
import sys
import time

import numpy as np
import pytest

from mocon.distribute import DONE, Job, Where, run_jobs
from mocon.distribute.job import THREAD_VARIABLES
from mocon.distribute.transfer import local_paths, pack, unpack, unpack_onto
from mocon.eval.harness import eval_dataset
from mocon.prior.dataset import SHARD_KEYS, load_dataset, prior_config, write_dataset


def test_packed_files_and_folders_unpack_under_their_names_and_back(tmp_path):
    src = tmp_path / "in" / "clip.kp.json"
    src.parent.mkdir()
    src.write_text("keypoints")
    out = tmp_path / "out" / "walk"
    (out / "checkpoint").mkdir(parents=True)
    (out / "checkpoint" / "current.npz").write_bytes(b"beam")
    paths = {"source": src, "out": out, "camera": tmp_path / "missing.json"}
    root = tmp_path / "worker"
    unpack(pack(paths, paths), root)
    local = local_paths(paths, root)
    assert local["source"].name == "clip.kp.json" and local["source"].read_text() == "keypoints"
    assert (local["out"] / "checkpoint" / "current.npz").read_bytes() == b"beam"
    assert not local["camera"].exists()
    (local["out"] / "physical.npz").write_bytes(b"motion")
    (local["out"] / "checkpoint" / "current.npz").write_bytes(b"later beam")
    unpack_onto(pack(local, ["out"]), paths)
    assert (out / "physical.npz").read_bytes() == b"motion"
    assert (out / "checkpoint" / "current.npz").read_bytes() == b"later beam"
    assert src.read_text() == "keypoints"


def test_prior_data_shards_on_ray_are_those_written_here(tmp_path, local_ray):
    ds = json.loads(json.dumps(prior_config()["dataset"]))
    ds["cmaes"]["generations"], ds["shard_size"] = 2, 2
    here = write_dataset(["walk"], tmp_path / "here", pairs=4, settings=ds, progress=False)
    on_ray = Where(ray="auto")
    there = write_dataset(["walk"], tmp_path / "ray", pairs=4, settings=ds, progress=False, where=on_ray)
    assert here["done"] == there["done"] == 2
    a, b = load_dataset(tmp_path / "here"), load_dataset(tmp_path / "ray")
    for k in SHARD_KEYS:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_eval_cases_on_ray_give_the_results_computed_here(tmp_path, local_ray):
    here = eval_dataset("embedded", "kinematic", tmp_path / "here")
    there = eval_dataset("embedded", "kinematic", tmp_path / "ray", where=Where(ray="auto"))
    assert here.computed == there.computed == 2 and not there.failed
    numbers = ("mpjpe", "pa_mpjpe", "e_s", "sigma_s", "e_fz", "frames")
    for a, b in zip(here.results, there.results, strict=True):
        assert (a["case"], a["method"]) == (b["case"], b["method"])
        assert {k: a[k] for k in numbers} == {k: b[k] for k in numbers}
    assert sorted(p.name for p in (tmp_path / "ray").glob("*/log.txt")) == ["log.txt", "log.txt"]


def scene_sdf_threads(resolution: int) -> dict:
    """A job: the thread variables it sees, and the CPU seconds of a scene SDF built by libigl, all
    threads' and this thread's."""
    from mocon.kinematic.scene import plane_mesh
    from mocon.kinematic.sdf import SceneSDF

    cpu, main = time.process_time(), time.thread_time()
    SceneSDF.from_mesh(plane_mesh(0.0), bounds=np.array([[-1, -1, -0.5], [1, 1, 0.5]]), resolution=resolution)
    return {"env": {v: os.environ.get(v) for v in THREAD_VARIABLES}, "cpu": time.process_time() - cpu,
            "main": time.thread_time() - main}  # fmt: skip


@pytest.mark.parametrize("where", ["local", "ray"])
def test_a_one_cpu_job_computes_on_one_thread(tmp_path, request, where):
    if where == "ray":
        request.getfixturevalue("local_ray")
        from ray import cloudpickle  # Ray's workers cannot import this test module: send its job by value

        cloudpickle.register_pickle_by_value(sys.modules[__name__])
        request.addfinalizer(lambda: cloudpickle.unregister_pickle_by_value(sys.modules[__name__]))
    jobs = [Job(f"sdf{i}", scene_sdf_threads, (64,), cpus=1) for i in range(2)]
    outcomes = run_jobs(jobs, Where(workers=2) if where == "local" else Where(ray="auto"), tmp_path,
                        progress=False)  # fmt: skip
    for o in outcomes:
        assert o.status == DONE, o.error
        assert o.value["env"] == dict.fromkeys(THREAD_VARIABLES, "1")
        assert o.value["main"] >= 0.9 * o.value["cpu"] > 0  # libigl left the other core alone


def test_a_job_run_here_sees_its_thread_count_only_while_it_runs(tmp_path, monkeypatch):
    monkeypatch.delenv("IGL_NUM_THREADS", raising=False)
    (outcome,) = run_jobs([Job("sdf", scene_sdf_threads, (8,), cpus=3)], Where(), tmp_path, progress=False)
    assert outcome.value["env"] == dict.fromkeys(THREAD_VARIABLES, "3")
    assert "IGL_NUM_THREADS" not in os.environ

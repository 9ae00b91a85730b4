"""Jobs as Ray tasks on a running cluster (``ray start --head`` on one machine, ``ray start
--address=HEAD:6379`` on the others) or on the Ray instance the caller already started.

Each job is one task that asks Ray for ``job.cpus`` CPUs and runs in a worker process started with the
thread variables set to them (:data:`~mocon.distribute.job.THREAD_VARIABLES`, as Ray's ``runtime_env``:
a library reads its variable once per process, so a worker that ran jobs of other CPUs is not reused
for it). No more tasks are in flight than the cluster's CPUs hold, so the object store holds the packed
inputs of the running ones only. A task whose worker dies is retried ``retries`` times by Ray, else
reported failed; a job that raised is not retried. How the files travel (shared file system or object
store): :mod:`mocon.distribute.transfer`.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from mocon.distribute.job import FAILED, Job, Outcome, execute, thread_environ
from mocon.distribute.transfer import local_paths, pack, sees_probe, unpack, unpack_onto
from mocon.errors import MoconError

TRANSFERS = ("auto", "shared", "store")


def connect(address: str) -> Any:
    """The ``ray`` module, connected to the cluster at ``address`` (``auto``: the local machine's) unless
    this process already started or joined one."""
    try:
        import ray
    except ImportError:
        raise MoconError("--ray needs Ray: pip install 'mocon[cluster]'") from None
    if not ray.is_initialized():
        try:
            ray.init(address=address, log_to_driver=False)
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise MoconError(
                f"--ray {address}: no Ray cluster to join ({exc}); start one with `ray start --head`"
            ) from None
    return ray


def _task(job: Job, packed: list[Any], overlay: dict[str, Any], probe: tuple[str, str],
          transfer: str) -> Outcome:  # fmt: skip
    """The body of a Ray task: the job on the driver's paths, or on unpacked copies (module docstring)."""
    if transfer != "store" and sees_probe(Path(probe[0]), probe[1]):
        return execute(job, overlay, transfer="shared")
    if transfer == "shared":
        import socket

        why = f"batch.yaml transfer is 'shared' but {socket.gethostname()} does not see {probe[0]}"
        return Outcome(job.name, FAILED, error=why)
    import ray

    with tempfile.TemporaryDirectory(prefix="mocon-job-") as tmp:
        root = Path(tmp)
        unpack(ray.get(packed[0]), root)
        paths = local_paths(job.paths, root)
        outcome = execute(job, overlay, paths, transfer="store")
        outcome.files = pack(paths, job.outputs)
    return outcome


def _capacity(ray: Any, cpus: int) -> int:
    return max(1, int(ray.cluster_resources().get("CPU", 0) // cpus))


def run_ray(jobs: Iterable[Job], address: str, retries: int, overlay: dict[str, Any],
            probe: tuple[str, str], transfer: str, started: Callable[[Job], None],
            finished: Callable[[Job, Outcome], None]) -> None:  # fmt: skip
    """Run the jobs as Ray tasks (module docstring); ``probe`` is (path, token) of the shared-FS probe."""
    if transfer not in TRANSFERS:
        raise MoconError(f"batch.yaml transfer: {transfer!r}; expected one of {', '.join(TRANSFERS)}")
    pending = list(jobs)
    if not pending:
        return
    ray = connect(address)
    need = max(j.cpus for j in pending)
    largest = max((n["Resources"].get("CPU", 0) for n in ray.nodes() if n["Alive"]), default=0)
    if largest < need:
        raise MoconError(f"--ray {address}: a job asks for {need} CPUs, the largest node has {largest:g}")
    remote = ray.remote(_task)
    inflight: dict[Any, Job] = {}
    pending.reverse()
    while pending or inflight:
        while pending and len(inflight) < _capacity(ray, need):
            job = pending.pop()
            packed = [] if transfer == "shared" else [ray.put(pack(job.paths, job.paths))]
            ref = remote.options(num_cpus=job.cpus, max_retries=retries, name=f"mocon {job.name}",
                                 runtime_env={"env_vars": thread_environ(job.cpus)}).remote(
                job, packed, overlay, probe, transfer
            )  # fmt: skip
            inflight[ref] = job
            started(job)
        ready, _ = ray.wait(list(inflight), num_returns=1)
        for ref in ready:
            job = inflight.pop(ref)
            try:
                outcome = ray.get(ref)
            except ray.exceptions.RayError as exc:
                first = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else ""
                outcome = Outcome.lost(job, f"its Ray task died ({type(exc).__name__}: {first})")
            if outcome.files is not None:
                unpack_onto(outcome.files, job.paths)
                outcome.files = None
            finished(job, outcome)

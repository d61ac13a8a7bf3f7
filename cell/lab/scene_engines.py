"""Where a run's scenes run: a local process pool (the default, no extra package) or Ray.

Both call the same scene function (:func:`cell.lab.scene_job.run_scene_job`) and hand each row to
the runner as it comes; the scenes' artefacts go to the run folder (on a cluster: storage every
node mounts at the same path). A scene's row depends on its job alone, so the engine and its
worker count change how long a run takes, never its report.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from typing import Any, Protocol

from cell.lab.scene_job import SceneJob, quiet_worker, run_scene_job
from core.errors import CellError

Row = dict[str, Any]


class SceneEngine(Protocol):
    """Runs scene jobs, calling ``on_row`` with each scene's row as it is done (any order)."""

    name: str

    def run(self, jobs: Sequence[SceneJob], on_row: Callable[[Row], None]) -> None: ...


class LocalEngine:
    """One spawned process per scene, ``workers`` at a time (spawned, not forked: PyBullet and
    Zenoh keep per-process state)."""

    name = "local"

    def __init__(self, workers: int) -> None:
        self.workers = max(1, workers)

    def run(self, jobs: Sequence[SceneJob], on_row: Callable[[Row], None]) -> None:
        if not jobs:
            return
        with ProcessPoolExecutor(
            max_workers=self.workers, mp_context=get_context("spawn"), initializer=quiet_worker
        ) as pool:
            futures = [pool.submit(run_scene_job, job) for job in jobs]
            for future in as_completed(futures):
                on_row(future.result())


RAY_HINT = "the Ray engine needs Ray, an optional extra: pip install 'pickcell[ray]'"
MAX_BATCH_SCENES = 8  # scenes per Ray task at most: a task is not one tiny job (Ray's advice) ...
TASKS_PER_CPU = 4  # ... and each CPU still gets a few, so the run's tail stays short
TASK_RETRIES = 3  # a task whose worker process died runs again (its scenes' torn folders removed)


def batch_size(scenes: int, cpus: int) -> int:
    """Scenes per Ray task: about :data:`TASKS_PER_CPU` tasks per CPU, 1 to :data:`MAX_BATCH_SCENES`
    scenes each (a clutter8 scene is tens of seconds: batching amortises Ray's per-task cost over
    long runs, and one scene per task balances short ones best)."""
    return max(1, min(MAX_BATCH_SCENES, scenes // (TASKS_PER_CPU * max(1, cpus))))


def run_scene_batch(jobs: list[SceneJob]) -> list[Row]:
    """A Ray task: run a few scenes one after another in this worker; only their rows go back
    (the artefacts are in the run folder)."""
    quiet_worker()
    return [run_scene_job(job) for job in jobs]


class RayEngine:
    """Scenes as Ray tasks in batches (:func:`batch_size`) on the cluster at ``address``
    (``HOST:PORT``), as many in flight as it has CPUs (or ``workers``, where fewer), collected with
    ``ray.wait`` as they finish. There is no local cluster here: Ray binds every interface, so
    ``cell scenario`` holds one in a loopback-only namespace (:mod:`cell.lab.ray_loopback`) and
    joins it. Workers write into the run folder, so on a cluster it must be on storage every node
    mounts at the same path."""

    name = "ray"

    def __init__(self, address: str, workers: int | None = None) -> None:
        self.address = address
        self.workers = workers

    def run(self, jobs: Sequence[SceneJob], on_row: Callable[[Row], None]) -> None:
        ray = require_ray()
        if not jobs:
            return
        ray.init(address=self.address, log_to_driver=False)
        try:
            task = ray.remote(num_cpus=1, max_retries=TASK_RETRIES)(run_scene_batch)
            cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
            slots = min(cpus, self.workers) if self.workers else cpus
            size = batch_size(len(jobs), slots)
            batches = [list(jobs[i : i + size]) for i in range(0, len(jobs), size)]
            pending: list[Any] = []

            def top_up() -> None:
                while batches and len(pending) < slots:
                    pending.append(task.remote(batches.pop(0)))

            top_up()
            while pending:
                ready, pending[:] = ray.wait(pending, num_returns=1)
                top_up()  # before this batch's rows are handled: no CPU waits on the report
                for ref in ready:
                    for row in ray.get(ref):
                        on_row(row)
        finally:
            ray.shutdown()


def require_ray() -> Any:
    """Ray, imported.

    Raises:
        CellError: Ray is not installed (the message says how to install it).
    """
    try:
        import ray
    except ImportError as exc:
        raise CellError(RAY_HINT) from exc
    return ray

"""A Ray cluster that nothing outside this machine can reach: a head started inside a network
namespace with only loopback (``unshare --net``), the command run beside it, the head stopped
after.

Ray 2.61 binds its GCS and raylet to every interface and its runtime-env agent to the address it
detects, whatever ``--node-ip-address=127.0.0.1`` says (docs/scale.md); in a namespace whose only
interface is ``lo`` there is nothing else to bind. The namespace has its own process ids too:
``ray stop`` picks its victims by command-line patterns (``monitor.py`` among them), and must see
only this cluster's processes, none of the machine's others. Used by ``cell scenario --engine
ray`` without ``--address``, ``cell bench sweep`` and the Ray tests.
"""

from __future__ import annotations

import shlex
import shutil
import sys
from pathlib import Path

from cell.lab.scene_engines import OBJECT_STORE_BYTES
from core.errors import CellError

RAY_PORT = 26379  # inside the namespace: nothing else listens there
STARTED = "RAY_HEAD_START_S"  # the line the script prints with the head's start time [s]


def ray_binary() -> Path:
    """The ``ray`` command beside this interpreter."""
    return Path(sys.executable).parent / "ray"


def in_loopback_namespace(command: str, num_cpus: int = 2, port: int = RAY_PORT) -> list[str]:
    """argv running ``command`` (a shell line) in a fresh network namespace with only loopback up,
    a Ray head of ``num_cpus`` CPUs on ``127.0.0.1:port`` started first (its start time printed
    as ``RAY_HEAD_START_S <seconds>`` on stderr) and stopped after.

    Raises:
        CellError: ``unshare`` is not installed (util-linux).
    """
    if shutil.which("unshare") is None:
        raise CellError("a loopback-only Ray cluster needs unshare (util-linux); or join one with --address")
    ray = shlex.quote(str(ray_binary()))
    start = (
        f"{ray} start --head --node-ip-address=127.0.0.1 --port={port} --include-dashboard=false "
        f"--num-cpus={num_cpus} --disable-usage-stats --object-store-memory={OBJECT_STORE_BYTES}"
    )
    script = (
        "set -e; ip link set lo up; export RAY_USAGE_STATS_ENABLED=0; "
        f"t0=$(date +%s.%N); {start} >/dev/null; t1=$(date +%s.%N); "
        f'awk "BEGIN {{ print \\"{STARTED}\\", $t1 - $t0 }}" >&2; '
        f"trap '{ray} stop --force >/dev/null 2>&1' EXIT; {command}"
    )
    return ["unshare", "--net", "--pid", "--fork", "--mount-proc", "--map-root-user", "sh", "-c", script]

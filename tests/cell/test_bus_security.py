"""Zenoh authentication, access control and TLS on loopback, with the cell's real bus."""

from __future__ import annotations

import asyncio
import json
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from cell.bus import BusParams, CellBus
from cell.monitor import open_session, send_command

HARDENED = Path(__file__).resolve().parents[2] / "configs" / "zenoh" / "hardened.json5"


def write_client(path: Path, user: str, password: str, ca: Path | None = None) -> str:
    config: dict = {"transport": {"auth": {"usrpwd": {"user": user, "password": password}}}}
    if ca is not None:
        config["transport"]["link"] = {"tls": {"root_ca_certificate": str(ca)}}
    path.write_text(json.dumps(config))
    return str(path)


def cell_config(tmp_path: Path, tls: dict[str, str] | None) -> Path:
    """The shipped hardened config with this test's files in place of /etc/pickcell."""
    users = tmp_path / "users.txt"
    users.write_text("operator:oppw\nviewer:viewpw\ncell:cellpw\n")
    text = HARDENED.read_text().replace("/etc/pickcell/zenoh-users.txt", str(users))
    text = text.replace('password: "change-me"', 'password: "cellpw"')
    for name, path in (tls or {}).items():
        text = text.replace(f"/etc/pickcell/{name}", path)
    if tls is None:  # no certificates: drop the tls block (tcp endpoints only)
        start = text.index("    link: {")
        end = text.index("    },\n  },\n  // Everyone")
        text = text[:start] + text[end + len("    },\n") :]
    out = tmp_path / "cell.json5"
    out.write_text(text)
    return out


async def serve(endpoint: str, config: Path) -> CellBus:
    bus = CellBus("secure", BusParams(listen=(endpoint,), zenoh_config=str(config), subscriber_wait_s=0.0))

    async def on_command(name: str) -> tuple[bool, str]:
        return True, f"{name} done"

    bus.on_command = on_command
    bus.state_of = lambda: "ready"
    await bus.open()
    return bus


def peers_after(connect: list[str], client: str, wait_s: float = 1.0) -> int:
    session = open_session(connect, client)
    time.sleep(wait_s)
    n = len(list(session.info.peers_zid()))
    session.close()
    return n


def test_wrong_credentials_cannot_connect_and_the_acl_lets_only_operators_command(tmp_path: Path) -> None:
    endpoint = "tcp/127.0.0.1:17821"
    config = cell_config(tmp_path, None)
    operator = write_client(tmp_path / "operator.json5", "operator", "oppw")
    viewer = write_client(tmp_path / "viewer.json5", "viewer", "viewpw")
    intruder = write_client(tmp_path / "intruder.json5", "operator", "guess")
    results: dict[str, object] = {}

    async def run() -> None:
        bus = await serve(endpoint, config)
        results["intruder_peers"] = await asyncio.to_thread(peers_after, [endpoint], intruder)
        results["viewer_peers"] = await asyncio.to_thread(peers_after, [endpoint], viewer)
        results["viewer_cmd"] = await asyncio.to_thread(
            send_command, [endpoint], "secure", "pause", 2.0, viewer
        )
        results["operator_cmd"] = await asyncio.to_thread(
            send_command, [endpoint], "secure", "pause", 2.0, operator
        )
        await bus.close()

    asyncio.run(run())
    assert results["intruder_peers"] == 0
    assert results["viewer_peers"] == 1
    assert results["viewer_cmd"] is None  # the ACL drops the query: no reply, nothing done
    assert results["operator_cmd"] == {
        "schema": 1,
        "accepted": True,
        "reason": "pause done",
        "state": "ready",
    }


@pytest.mark.skipif(shutil.which("openssl") is None, reason="openssl makes the test certificates")
def test_tls_endpoint_serves_clients_that_trust_its_ca(tmp_path: Path) -> None:
    def sh(*args: str) -> None:
        subprocess.run(args, cwd=tmp_path, check=True, capture_output=True)

    sh(
        "openssl",
        "req",
        "-x509",
        "-newkey",
        "rsa:2048",
        "-nodes",
        "-keyout",
        "ca.key",
        "-out",
        "ca.pem",
        "-days",
        "2",
        "-subj",
        "/CN=pickcell-test-ca",
    )
    sh(
        "openssl",
        "req",
        "-newkey",
        "rsa:2048",
        "-nodes",
        "-keyout",
        "cell.key",
        "-out",
        "cell.csr",
        "-subj",
        "/CN=localhost",
    )
    (tmp_path / "san.ext").write_text("subjectAltName=DNS:localhost\n")
    sh(
        "openssl",
        "x509",
        "-req",
        "-in",
        "cell.csr",
        "-CA",
        "ca.pem",
        "-CAkey",
        "ca.key",
        "-CAcreateserial",
        "-out",
        "cell.pem",
        "-days",
        "2",
        "-extfile",
        "san.ext",
    )
    files = {n: str(tmp_path / n) for n in ("ca.pem", "cell.key", "cell.pem")}
    config = cell_config(tmp_path, files)
    endpoint = "tls/localhost:17822"
    trusted = write_client(tmp_path / "trusted.json5", "operator", "oppw", tmp_path / "ca.pem")
    results: dict[str, object] = {}

    async def run() -> None:
        bus = await serve(endpoint, config)
        results["tls"] = await asyncio.to_thread(send_command, [endpoint], "secure", "resume", 3.0, trusted)
        plain = write_client(tmp_path / "plain.json5", "operator", "oppw")
        results["plain_tcp_peers"] = await asyncio.to_thread(peers_after, ["tcp/127.0.0.1:17822"], plain)
        await bus.close()

    asyncio.run(run())
    assert results["tls"] == {"schema": 1, "accepted": True, "reason": "resume done", "state": "ready"}
    assert results["plain_tcp_peers"] == 0

"""``saac.bench run`` and Ray beyond one process: a real Ray head (``ray start --head``) on
loopback, a tiny protocol run through it with ``--address`` and reported, an address where no
head runs failing fast through the CLI's ``error:`` path, and the embedded local Ray of a plain
``run`` listening on the loopback address only.

The head is this test's own: started with ``--block`` in a new session, with a temporary dir of
its own, and stopped by killing that session's process group (``ray stop`` would stop every
Ray on the machine). Its processes are told apart by a marker in their environment, which the
raylet's workers inherit too; the teardown checks that none is left.
"""

from __future__ import annotations

import ipaddress
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from saac.bench.protocol import _head_endpoint, _loopback_ray
from saac.bench.runner import read_json, run_dir

# Each test starts a Ray instance: under pytest-xdist they share one worker (make test, --dist loadgroup).
pytestmark = pytest.mark.xdist_group("ray")

MARKER = "SAAC_TEST_RAY_HEAD"
"""Environment variable set to the head's temp dir in every process of the test's head."""
TINY = ["--preset", "demo", "--models", "SA3C", "--runs", "1", "--frames", str(16 * 20 * 4), "--n-envs", "16",
        "--n-steps", "20", "--val-every", "2", "--val-episodes", "2", "--test-seeds", "2", "--test-episodes", "1",
        "--schemes", "map,vote5", "--table-scheme", "vote5", "--variance-checkpoints", "2", "--variance-steps", "20",
        "--vote-states", "2", "--lstm-hidden-size", "16", "--head-dim", "16", "--net-arch", "16", "--no-progress"]  # fmt: skip


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def marked_pids(marker: str) -> list[int]:
    """Live (non-zombie) processes whose environment holds ``MARKER=marker``."""
    tag = f"{MARKER}={marker}".encode()
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            if (
                tag in (proc / "environ").read_bytes().split(b"\0")
                and (proc / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
            ):
                found.append(int(proc.name))
        except OSError:  # gone meanwhile, or not ours to read
            continue
    return found


def cli_env(base: dict[str, str]) -> dict[str, str]:
    # Ray swaps a loopback address for the machine's own: this keeps the driver on 127.0.0.1
    return {**base, "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "OMP_NUM_THREADS": "1"}


@pytest.fixture
def ray_head() -> Iterator[tuple[str, dict[str, str], Path]]:
    """A one-CPU Ray head on 127.0.0.1: its address, the environment to reach it, its temp dir."""
    temp = Path(tempfile.mkdtemp(prefix="saac-ray-"))  # short: Ray's unix sockets live under it (108-byte paths)
    port = free_port()
    env = cli_env({**os.environ, "RAY_TMPDIR": str(temp), "TMPDIR": str(temp), MARKER: str(temp)})
    ports = ["--ray-client-server-port", "--dashboard-agent-listen-port", "--dashboard-agent-grpc-port",
             "--runtime-env-agent-port", "--metrics-export-port", "--node-manager-port", "--object-manager-port"]  # fmt: skip
    cmd = [str(Path(sys.executable).with_name("ray")), "start", "--head", "--block", "--node-ip-address", "127.0.0.1",
           "--port", str(port), "--num-cpus", "1", "--temp-dir", str(temp), "--include-dashboard", "false",
           "--disable-usage-stats", "--object-store-memory", str(100 * 2**20)]  # fmt: skip
    for flag in ports:  # none of Ray's fixed defaults, which another Ray on the machine may hold
        cmd += [flag, str(free_port())]
    with open(temp / "head.log", "wb") as log:  # the head keeps its own copy of the descriptor
        head = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if head.poll() is not None or time.monotonic() > deadline:
                    pytest.fail(f"the Ray head did not start:\n{(temp / 'head.log').read_text()[-3000:]}")
                time.sleep(0.5)
        assert marked_pids(str(temp)), "the marker must find the head's processes, or the teardown check sees nothing"
        yield f"127.0.0.1:{port}", env, temp
    finally:
        os.killpg(head.pid, signal.SIGKILL)  # the whole session at once (a SIGTERM drains for 30 s)
        head.wait(timeout=30)
        deadline = time.monotonic() + 15
        while (left := marked_pids(str(temp))) and time.monotonic() < deadline:
            time.sleep(0.5)
        for pid in left:  # a process that left the group: end it too, then fail
            os.kill(pid, signal.SIGKILL)
        shutil.rmtree(temp, ignore_errors=True)
        assert not left, f"the Ray head left processes behind: {left}"


def test_a_protocol_runs_on_a_ray_head_given_by_address_then_reports(ray_head, tmp_path):
    address, env, temp = ray_head
    results = tmp_path / "results"
    run = subprocess.run([sys.executable, "-m", "saac.bench", "run", *TINY, "--results", str(results), "--address", address],
                         env=env, capture_output=True, text=True, timeout=400)  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    assert "1 run(s) worked on" in run.stdout
    state = read_json(run_dir(results, "saac/CueRecall-v0", "SA3C", 0) / "state.json")
    assert state["status"] == "done" and state["frames"] == 16 * 20 * 4
    assert len(list(temp.glob("session_2*"))) == 1  # the head's session only: no local Ray was started beside it
    report = subprocess.run([sys.executable, "-m", "saac.bench", "report", str(results), "--no-plots", "--reps", "50"],
                            env=env, capture_output=True, text=True, timeout=200)  # fmt: skip
    assert report.returncode == 0, report.stderr[-3000:]
    assert "Table 2" in report.stdout and "SA3C" in report.stdout
    assert (results / "report" / "table2.md").exists()


def test_an_address_without_a_head_fails_within_30_s_naming_it(tmp_path):
    address = f"127.0.0.1:{free_port()}"
    t0 = time.monotonic()
    run = subprocess.run([sys.executable, "-m", "saac.bench", "run", *TINY, "--results", str(tmp_path / "r"), "--address", address],
                         env=cli_env(dict(os.environ)), capture_output=True, text=True, timeout=120)  # fmt: skip
    elapsed = time.monotonic() - t0
    assert run.returncode == 1 and elapsed < 30, (elapsed, run.stderr[-2000:])
    message = run.stderr.strip().splitlines()[-1]
    assert message.startswith("error: no Ray head answers at") and address in message and "ray start --head" in message


def test_addresses_are_read_as_host_and_port():
    assert _head_endpoint("10.0.0.5:6379") == ("10.0.0.5", 6379)
    assert _head_endpoint("ray://head.example:10001") == ("head.example", 10001)
    assert _head_endpoint("[::1]:6379") == ("::1", 6379)
    with pytest.raises(ValueError, match="host:port"):
        _head_endpoint("head-without-port")


def listening(pids: list[int]) -> list[tuple[str, int, int]]:
    """``(address, port, pid)`` of every TCP socket in the LISTEN state that ``pids`` hold, read
    from ``/proc`` (their fds' socket inodes matched in ``/proc/net/tcp`` and ``tcp6``)."""
    inodes: dict[int, int] = {}
    for pid in pids:
        try:
            for fd in Path(f"/proc/{pid}/fd").iterdir():
                link = os.readlink(fd)
                if link.startswith("socket:["):
                    inodes[int(link[len("socket:[") : -1])] = pid
        except OSError:  # gone meanwhile
            continue
    found = []
    for table in ("tcp", "tcp6"):
        for line in Path(f"/proc/net/{table}").read_text().splitlines()[1:]:
            fields = line.split()
            (ip_hex, port_hex), state, inode = fields[1].split(":"), fields[3], int(fields[9])
            if state != "0A" or inode not in inodes:  # 0A: LISTEN
                continue
            raw = bytes.fromhex(ip_hex)  # 32-bit words in host (little-endian) order
            raw = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
            found.append((str(ipaddress.ip_address(raw)), int(port_hex, 16), inodes[inode]))
    return found


def is_loopback(address: str) -> bool:
    ip = ipaddress.ip_address(address)
    mapped = getattr(ip, "ipv4_mapped", None)  # ::ffff:127.0.0.1, an IPv6 socket's loopback IPv4
    return ip.is_loopback or (mapped is not None and mapped.is_loopback)


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
    except OSError:
        return ""


def test_a_plain_run_starts_a_local_ray_that_listens_on_loopback_only(tmp_path):
    marker = f"local-{tmp_path.name}"
    env = {**os.environ, MARKER: marker, "OMP_NUM_THREADS": "1"}
    env.pop("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", None)  # the run's own settings, not the test's
    env.pop("RAY_ADDRESS", None)
    argv = [sys.executable, "-m", "saac.bench", "run", *TINY, "--frames", str(16 * 20 * 40), "--results", str(tmp_path / "r"),
            "--num-cpus", "1"]  # fmt: skip
    with open(tmp_path / "run.log", "wb") as log:
        proc = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    seen: set[tuple[str, int, int]] = set()
    names: dict[int, set[str]] = {}  # the process titles each pid had (a Ray worker's changes as it takes a task)
    worker_since = None
    try:
        deadline = time.monotonic() + 300
        while proc.poll() is None and time.monotonic() < deadline:
            pids = marked_pids(marker)
            for pid in pids:
                names.setdefault(pid, set()).add(cmdline(pid))
            seen |= set(listening(pids))
            if worker_since is None and any(n.startswith("ray::execute_run") for n in set().union(*names.values())):
                worker_since = time.monotonic()
            if worker_since is not None and time.monotonic() - worker_since > 2.0:
                break  # the run's worker is at work: every Ray process of the run is up
            time.sleep(0.2)
        assert worker_since is not None, f"no run's worker seen:\n{(tmp_path / 'run.log').read_text()[-3000:]}"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
        deadline = time.monotonic() + 15
        while (left := marked_pids(marker)) and time.monotonic() < deadline:
            time.sleep(0.5)
        for pid in left:  # a process that left the group: end it too, then fail
            os.kill(pid, signal.SIGKILL)
    assert not left, f"the run left Ray processes behind: {left}"
    servers = " ".join(" ".join(names[pid]) for _, _, pid in seen)
    assert all(name in servers for name in ("gcs_server", "raylet", "ray::execute_run")), seen  # the listeners were seen
    outside = {sock: sorted(n[:60] for n in names[sock[2]]) for sock in seen if not is_loopback(sock[0])}
    assert not outside, f"listening beyond the loopback address: {outside}"


def test_the_loopback_switch_of_a_local_ray_is_undone_after_it_so_a_later_join_is_as_before():
    import ray._private.ray_constants as constants

    name = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
    before = (os.environ.get(name), constants.ENABLE_RAY_CLUSTER)
    with _loopback_ray():
        assert os.environ[name] == "0" and constants.ENABLE_RAY_CLUSTER is False
    assert (os.environ.get(name), constants.ENABLE_RAY_CLUSTER) == before

"""Load test of ``POST /v1/decide`` on loopback: a client holding N concurrent keep-alive
connections for a fixed time, then one JSON line with throughput, latency percentiles and
failures.

Two modes:
* ``--rate R`` (default 2000/s): open loop. Requests are scheduled at a constant total rate R
  spread over the connections; latency is measured from the *scheduled* send time, so a server
  that falls behind is charged for the queueing it causes (no coordinated omission).
* ``--rate 0``: closed loop, every connection sends its next request as soon as the answer
  arrives: the maximum throughput. Latency is then ~ connections / throughput (Little's law).

Without ``--url`` it starts ``hrcopt serve`` itself on a free loopback port (temporary
database) and stops it at the end. Everything stops by itself after ``--duration`` seconds.

    python bench/load_decide.py --connections 100 --duration 20 --rate 2000
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from urllib.parse import urlsplit

BODIES = [
    {"metrics": "C2", "given": {"human": "g"}},
    {"metrics": "C2", "given": {"human": "b"}},
    {"metrics": "C1", "given": {"human": "w"}},
    {"metrics": "C3", "given": {"human": "g"}, "humans": {"human": {"g": 0.6, "w": 0.2, "b": 0.2}},
     "parameters": {"human_times": [20, 0, 20], "robot_times": [60, 20, 60]}},
]


def request_bytes(host: str, port: int, body: dict, pad: int = 0) -> bytes:
    data = json.dumps(body).encode() + b" " * pad
    head = (f"POST /v1/decide HTTP/1.1\r\nHost: {host}:{port}\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(data)}\r\nConnection: keep-alive\r\n\r\n").encode()
    return head + data


async def connection(host: str, port: int, index: int, deadline: float, interval: float, t0: float,
                     latencies: list[float], failures: list[str], uncached: bool = False) -> None:
    try:
        reader, writer = await asyncio.open_connection(host, port)
    except OSError as exc:
        failures.append(f"connect: {exc}")
        return
    requests = [request_bytes(host, port, b) for b in BODIES]
    k = 0
    next_at = t0
    clock = time.perf_counter  # uvloop's loop.time() has a 1 ms resolution
    try:
        while True:
            if interval:
                now = clock()
                if next_at > now:
                    await asyncio.sleep(next_at - now)
                scheduled = next_at
                next_at += interval
            else:
                scheduled = clock()
            if scheduled >= deadline:
                break
            if uncached:  # trailing blanks make each body new to the server's answer cache (LRU of 1024)
                writer.write(request_bytes(host, port, BODIES[(index + k) % len(BODIES)], (index * 37 + k) % 4096))
            else:
                writer.write(requests[(index + k) % len(requests)])
            k += 1
            head = await reader.readuntil(b"\r\n\r\n")
            status = int(head.split(b" ", 2)[1])
            length = 0
            for line in head.split(b"\r\n"):
                if line[:15].lower() == b"content-length:":
                    length = int(line[15:])
            body = await reader.readexactly(length)
            latencies.append(clock() - scheduled)
            if status != 200 or b'"action"' not in body:  # the decision's action (POST /v1/decide)
                failures.append(f"status {status}: {body[:120]!r}")
    except (OSError, asyncio.IncompleteReadError, ValueError) as exc:
        failures.append(f"connection {index}: {type(exc).__name__}: {exc}")
    finally:
        writer.close()


async def run(host: str, port: int, connections: int, duration: float, rate: float, uncached: bool = False) -> dict:
    interval = connections / rate if rate > 0 else 0.0
    t0 = time.perf_counter() + 0.2
    deadline = t0 + duration
    latencies: list[float] = []
    failures: list[str] = []
    # spread the connections' schedules evenly over one interval
    tasks = []
    for i in range(connections):
        start = t0 + (i / connections) * interval if interval else t0
        tasks.append(connection(host, port, i, deadline, interval, start, latencies, failures, uncached))
    await asyncio.gather(*tasks)
    elapsed = max(duration, time.perf_counter() - t0)
    latencies.sort()

    def pct(p: float) -> float:
        return round(1000 * latencies[min(len(latencies) - 1, int(p / 100 * len(latencies)))], 3) if latencies else float("nan")

    return {"mode": "open-loop" if rate > 0 else "closed-loop", "target_rate": rate, "connections": connections, "uncached": uncached,
            "duration_s": duration, "requests": len(latencies), "throughput_rps": round(len(latencies) / elapsed, 1),
            "p50_ms": pct(50), "p90_ms": pct(90), "p99_ms": pct(99), "max_ms": round(1000 * latencies[-1], 3) if latencies else None,
            "failures": len(failures), "failure_examples": failures[:3]}


def _cpu_seconds(proc: subprocess.Popen | None) -> float | None:
    """User + system CPU time of the server process (None without psutil or a server of ours)."""
    if proc is None:
        return None
    try:
        import psutil
    except ImportError:
        return None
    t = psutil.Process(proc.pid).cpu_times()
    return t.user + t.system


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(port: int, db: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-m", "hrcopt.cli.main", "serve", "--host", "127.0.0.1", "--port", str(port),
                             "--db", db, "--token", "bench-token-of-16-chars"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    for _ in range(200):
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=0.5):
                return proc
        except OSError:
            if proc.poll() is not None:
                raise SystemExit(f"the server exited: {proc.stderr.read().decode()}") from None
            time.sleep(0.1)
    proc.kill()
    raise SystemExit("the server did not start within 20 s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--url", help="base URL of a running server on loopback (default: start one)")
    ap.add_argument("--connections", type=int, default=100)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--rate", type=float, default=2000.0, help="total requests/s (open loop); 0: closed loop, as fast as possible")
    ap.add_argument("--uncached", action="store_true", help="make every body new to the server's answer cache (worst case)")
    args = ap.parse_args()
    if not (1 <= args.connections <= 1000 and 0 < args.duration <= 120):
        raise SystemExit("--connections must be in 1..1000 and --duration in (0, 120] s")
    proc = None
    tmp = None
    if args.url:
        parts = urlsplit(args.url)
        host, port = parts.hostname or "127.0.0.1", parts.port or 80
        if host not in ("127.0.0.1", "localhost", "::1"):
            raise SystemExit("this load test targets loopback only")
    else:
        tmp = tempfile.TemporaryDirectory()
        host, port = "127.0.0.1", free_port()
        proc = start_server(port, os.path.join(tmp.name, "bench.sqlite"))
    server_cpu = None
    try:
        try:
            import uvloop

            uvloop.install()
        except ImportError:
            pass
        before = _cpu_seconds(proc)
        result = asyncio.run(run(host, port, args.connections, args.duration, args.rate, args.uncached))
        after = _cpu_seconds(proc)
        if before is not None and after is not None:
            server_cpu = after - before
    finally:
        if proc is not None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
        if tmp is not None:
            tmp.cleanup()
    if server_cpu is not None and result["requests"]:
        # independent of the other jobs on the machine: the server's own CPU per decision
        result["server_cpu_s"] = round(server_cpu, 2)
        result["server_cpu_us_per_request"] = round(1e6 * server_cpu / result["requests"], 1)
    result["load_average_after"] = round(os.getloadavg()[0], 2)
    result["server"] = "started by the bench (hrcopt serve, 1 process)" if proc is not None else args.url
    print(json.dumps(result))


if __name__ == "__main__":
    main()

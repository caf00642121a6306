#!/usr/bin/env python3
"""32 concurrent SSH sessions against `infoseeker serve` (the real OpenSSH client in tmux, on
loopback): one session keeps stepping an episode while every other session's key-to-frame
time is measured (a pane change seen by `tmux capture-pane`, so the figure includes tmux's own
latency), then the server's CPU is read from /proc while every session is idle.

Usage: benches/serve_sessions.py [BINARY] (default target/debug/infoseeker)."""

import os, statistics, subprocess, sys, tempfile, threading, time

BIN = sys.argv[1] if len(sys.argv) > 1 else "target/debug/infoseeker"
N = 32
home = tempfile.mkdtemp()
sock = f"serve-bench-{os.getpid()}"
port = 20000 + os.getpid() % 20000


def tmux(*args):
    return subprocess.run(["tmux", "-L", sock, "-f", "/dev/null", *args],
                          capture_output=True, text=True).stdout


subprocess.run(["ssh-keygen", "-q", "-t", "ed25519", "-N", "", "-f", f"{home}/k"], check=True)
os.rename(f"{home}/k.pub", f"{home}/ak")
env = dict(os.environ, HOME=home, XDG_CONFIG_HOME=f"{home}/c", XDG_DATA_HOME=f"{home}/d")
server = subprocess.Popen([BIN, "serve", "--listen", f"127.0.0.1:{port}", "--host-key",
                           f"{home}/hk", "--authorized-keys", f"{home}/ak", "--log",
                           f"{home}/log", "--max-sessions", str(N), "--task", "nav/basic",
                           "--agent", "bayes"], env=env, stderr=subprocess.DEVNULL)


def log():
    try:
        return open(f"{home}/log").read()
    except OSError:
        return ""


def wait(cond, what, limit=60):
    end = time.time() + limit
    while not cond():
        if time.time() > end:
            sys.exit(f"timed out waiting for {what}")
        time.sleep(0.05)


wait(lambda: "listening on" in log(), "the server")
ssh = (f"env LANG=C.UTF-8 ssh -F /dev/null -tt -p {port} -i {home}/k -o StrictHostKeyChecking=no "
       f"-o UserKnownHostsFile=/dev/null -o IdentitiesOnly=yes -o BatchMode=yes -o LogLevel=ERROR "
       f"-o SendEnv=LANG s@127.0.0.1")
tmux("new-session", "-d", "-s", "t", "-n", "w0", "-x", "80", "-y", "24", "sh")
for i in range(1, N):
    tmux("new-window", "-d", "-t", "t", "-n", f"w{i}", "sh")
for i in range(N):
    tmux("resize-window", "-t", f"t:w{i}", "-x", "80", "-y", "24")
    tmux("send-keys", "-t", f"t:w{i}", "-l", ssh)
    tmux("send-keys", "-t", f"t:w{i}", "Enter")
wait(lambda: f"({N} active)" in log(), f"{N} sessions")
time.sleep(2)

stop = False


def stepper():
    while not stop:
        tmux("send-keys", "-t", "t:w0", "s")
        time.sleep(0.05)


th = threading.Thread(target=stepper)
th.start()
lat = []
for round_ in range(3):
    for i in range(1, N):
        before = tmux("capture-pane", "-p", "-t", f"t:w{i}")
        t0 = time.perf_counter()
        tmux("send-keys", "-t", f"t:w{i}", "Tab")
        while tmux("capture-pane", "-p", "-t", f"t:w{i}") == before:
            if time.perf_counter() - t0 > 5:
                break
        lat.append((time.perf_counter() - t0) * 1000)
stop = True
th.join()

time.sleep(1)
tick = os.sysconf("SC_CLK_TCK")


def cpu():
    f = open(f"/proc/{server.pid}/stat").read().rsplit(")", 1)[1].split()
    return int(f[11]) + int(f[12])


c0, t0 = cpu(), time.time()
time.sleep(10)
c1, t1 = cpu(), time.time()
idle = (c1 - c0) / tick / (t1 - t0) * 100
lat.sort()
print(f"{N} sessions, one stepping every 50 ms; key-to-frame per other session over "
      f"{len(lat)} keys: median {statistics.median(lat):.1f} ms, "
      f"p95 {lat[int(len(lat) * 0.95)]:.1f} ms, max {lat[-1]:.1f} ms")
print(f"server CPU with all {N} sessions idle: {idle:.2f}% of one core over {t1 - t0:.0f} s")
tmux("kill-server")
server.kill()

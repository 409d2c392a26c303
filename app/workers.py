"""`python -m app --workers N`: N FlapLab worker processes behind nginx, the one public door.

Python runs a room's updates on one core at a time; rooms are independent, so N processes
(each with rooms of its own) use N cores. The launcher here:

1. makes a private directory (mode 0700) and a per-launch secret;
2. starts N workers (`python -m app.workers serve ...`), each on a Unix socket in that
   directory, each making room ids that start with its name (`w0-`, `w1-`, ...);
3. writes nginx's config (`nginx_config`) into the directory and starts nginx on the public
   `--host`/`--port`: it routes `/r/<id>...` (pages and websockets) and
   `/api/rooms/<id>...` by the id's prefix to its worker, the entrance (`GET /`,
   `POST /share`, `POST /api/rooms`) round robin over the workers, the stateless POSTs
   (solve, forces, sweeps, Jacobian) to any worker, and the rest of `/api` (the default room
   of `/api/design`, exports of it, health) to worker 0;
4. watches: a worker that dies is started again (its rooms are lost: their pages say so and
   offer a copy of the design, which each worker journals in the directory); nginx dying,
   SIGINT or SIGTERM stop everything.

Why nginx (not HAProxy): one `map` routes by path prefix, websockets need two headers, it
serves Unix-socket upstreams, `nginx -t` checks a config, and it is the proxy people already
run in front of web apps (TLS, HTTP/2). Why Unix sockets plus a secret header: on this host
the 0700 directory is the door (no port but the public one is open, no other user can
connect); on other hosts (docs/deploying.md) a worker listens on TCP and the secret header,
which nginx adds to every request, is what it trusts. Both hold here (defence in depth).

The worker side (`serve_worker`, `ProxyDoor`) is at the end. This module is over ~350 lines
because launcher, config and the worker's door belong together (one protocol).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

SECRET_HEADER = "X-FlapLab-Proxy"
SECRET_ENV = "FLAPLAB_PROXY_SECRET"
EDITOR_ENV = "FLAPLAB_EDITOR_TOKEN"      # review mode: worker 0's presenter room
NGINX_CANDIDATES = ("nginx", "/usr/sbin/nginx")
INSTALL_HINT = ("FlapLab --workers needs nginx, the reverse proxy in front of the workers. "
                "Install it with: sudo apt-get install nginx   (Debian / Ubuntu; only the "
                "binary is used: the system service need not run)")
READY_TIMEOUT_S = 120.0
STOP_TIMEOUT_S = 8.0
WATCH_EVERY_S = 0.2
#: The stateless API: whatever worker answers gives the same answer (bodies name designs).
STATELESS_POSTS = ("solve", "forces", "forces/synthesize", "sweep", "jacobian")


def prefix_of(index: int) -> str:
    """The room-id prefix of worker `index` (what the proxy routes by)."""
    return f"w{index}-"


def share(total: int, workers: int, index: int) -> int:
    """Worker `index`'s part of a total limit spread over `workers` (at least 1)."""
    return max(1, total // workers + (1 if index < total % workers else 0))


# ---------------------------------------------------------------- nginx's config


@dataclass(frozen=True)
class ProxyConfig:
    """What nginx's config is made of.

    Attributes:
        listen: the public address, as nginx writes it (`127.0.0.1:8000`, `[::1]:8000`).
        workers: each worker's address: `unix:/path` or `host:port`.
        secret: the per-launch secret nginx adds (`SECRET_HEADER`) to every request.
        directory: nginx's own files (pid, temp); None for a config meant for a system
            nginx (`deploy/`), which keeps its defaults.
        review: review mode (one presenter room in worker 0: everything goes there).
        route: "prefix" (the id names its worker) or "hash" (consistent hashing of the id;
            kept to measure that it cannot place rooms made by a POST).
        max_body_bytes, header_timeout_s, max_connections: limits.
        user: the user nginx's worker processes run as (only when started as root).
        tls: (certificate, key) files: listen with TLS (`deploy/`).
    """

    listen: str
    workers: tuple[str, ...]
    secret: str
    directory: str | None = None
    review: bool = False
    route: str = "prefix"
    max_body_bytes: int = 64 * 1024
    header_timeout_s: float = 10.0
    max_connections: int = 1024
    user: str | None = None
    tls: tuple[str, str] | None = None
    server_names: tuple[str, ...] = field(default=())


def nginx_config(c: ProxyConfig) -> str:
    """nginx's whole config (for `nginx -c`), or with `directory=None` a config whose
    `http {}` part a system nginx can include."""
    if not re.fullmatch(r"[A-Za-z0-9_./-]+", c.secret):
        raise ValueError("the proxy secret must be URL-safe characters (no quotes or spaces)")
    n = len(c.workers)
    upstreams = "".join(_upstream(f"flaplab_w{k}", [a]) for k, a in enumerate(c.workers))
    upstreams += _upstream("flaplab_any", c.workers, "least_conn;")
    upstreams += _upstream("flaplab_entrance", c.workers)   # round robin: rooms spread
    upstreams += _upstream("flaplab_hashed", c.workers, "hash $flaplab_room consistent;")
    w0 = "flaplab_w0"
    by_id = "".join(f"        ~^\\S+\\ /(?:r|api/rooms)/{prefix_of(k)}  flaplab_w{k};\n"
                    for k in range(n)) if c.route == "prefix" else ""
    posts = "|".join(p.replace("/", "\\/") for p in STATELESS_POSTS)
    entrance = w0 if c.review else "flaplab_entrance"
    any_worker = w0 if c.review else "flaplab_any"
    routes = (f"{by_id}"
              f"        ~^\\S+\\ /(?:r|api/rooms)/[^/]   flaplab_hashed;\n"
              f"        ~^GET\\ /$                       {entrance};\n"
              f"        ~^POST\\ /(?:share|api/rooms)$   {entrance};\n"
              f"        ~^POST\\ /api/(?:{posts})$       {any_worker};\n"
              f"        ~^\\S+\\ /(?:api|viewer)         {w0};\n"
              f"        default                        {any_worker};\n")
    tls = (f"        ssl_certificate {c.tls[0]};\n        ssl_certificate_key {c.tls[1]};\n"
           if c.tls else "")
    http = _HTTP.format(
        upstreams=upstreams, routes=routes, secret=c.secret, secret_header=SECRET_HEADER,
        listen=c.listen + (" ssl" if c.tls else ""), tls=tls,
        names=" ".join(c.server_names) or "_", body=c.max_body_bytes,
        header_timeout=f"{c.header_timeout_s:g}s", temp=_temp_paths(c.directory))
    if c.directory is None:
        return http
    user = f"user {c.user};\n" if c.user else ""
    return _MAIN.format(user=user, pid=os.path.join(c.directory, "nginx.pid"),
                        connections=c.max_connections, http=http)


def _upstream(name: str, addresses: Sequence[str], how: str = "") -> str:
    servers = "".join(f"        server {a} max_fails=0;\n" for a in addresses)
    how = f"        {how}\n" if how else ""
    return f"    upstream {name} {{\n{how}{servers}        keepalive 16;\n    }}\n"


def _temp_paths(directory: str | None) -> str:
    if directory is None:
        return ""
    kinds = ("client_body", "proxy", "fastcgi", "uwsgi", "scgi")
    return "".join(f"    {k}_temp_path {os.path.join(directory, k)};\n" for k in kinds)


_MAIN = """\
# FlapLab --workers: generated by app/workers.py at each launch (do not edit).
{user}daemon off;
worker_processes 1;
pid {pid};
error_log stderr alert;   # not each failed connect to a restarting worker
events {{
    worker_connections {connections};
}}
http {{
{http}}}
"""

_HTTP = """\
{temp}{upstreams}
    # Which worker: a room's paths by the worker its id names; the entrance round robin;
    # the stateless API anywhere; the rest of /api (the default room's) to worker 0.
    map "$request_method $uri" $flaplab_upstream {{
{routes}    }}
    map $uri $flaplab_room {{
        ~^/(?:r|api/rooms)/(?<id>[^/]+)  $id;
        default                         "";
    }}
    map $http_upgrade $flaplab_connection {{
        default upgrade;
        ""      "";
    }}

    server {{
        listen {listen};
        server_name {names};
{tls}        access_log off;
        server_tokens off;
        client_max_body_size {body};
        client_header_timeout {header_timeout};
        client_body_timeout {header_timeout};

        location / {{
            proxy_pass http://$flaplab_upstream;
            proxy_http_version 1.1;
            proxy_set_header Host $http_host;
            proxy_set_header Upgrade $http_upgrade;
            proxy_set_header Connection $flaplab_connection;
            proxy_set_header X-Forwarded-Proto $scheme;
            proxy_set_header X-Forwarded-For $remote_addr;
            proxy_set_header {secret_header} "{secret}";
            proxy_buffering off;
            proxy_read_timeout 1h;
            proxy_send_timeout 1h;
            proxy_next_upstream off;
            error_page 502 504 = @restarting;
        }}
        location @restarting {{
            default_type text/html;
            add_header Retry-After 3 always;
            return 503 "<!doctype html><title>FlapLab is restarting</title><p>The part of \
FlapLab that holds this page is restarting. Reload in a few seconds.</p>";
        }}
    }}
"""


# ---------------------------------------------------------------- the launcher


def find_nginx() -> str | None:
    for candidate in NGINX_CANDIDATES:
        found = shutil.which(candidate)
        if found:
            return found
    return None


@dataclass
class Worker:
    """One worker process and how to start it again."""

    index: int
    address: str               # the Unix socket's path
    argv: list[str]
    proc: subprocess.Popen | None = None
    started: float = 0.0
    restarts: int = 0


def worker_argv(index: int, address: str, state: str, url: str, options) -> list[str]:
    """The command line of worker `index` (its part of the limits, its socket)."""
    n = options.workers
    argv = [sys.executable, "-m", "app.workers", "serve", "--index", str(index),
            "--listen", address, "--state-dir", state, "--url", url,
            "--preset", options.preset, "--idle-minutes", str(options.idle_minutes),
            "--max-rooms", str(share(options.max_rooms, n, index)),
            "--max-viewers", str(share(options.max_viewers, n, index)),
            "--max-viewers-per-room", str(options.max_viewers_per_room),
            "--bound", options.host]
    for name in options.allowed_host:
        argv += ["--allowed-host", name]
    if options.review:
        argv.append("--review")
    return argv


def launch(options) -> int:
    """Run the workers and nginx until SIGINT / SIGTERM; the process exit code."""
    from .server import bind_socket, lab_url

    nginx = find_nginx()
    if nginx is None:
        print(INSTALL_HINT, file=sys.stderr)
        return 2
    try:
        probe = bind_socket(options.host, options.port)   # is the port free? (and port 0)
    except OSError as err:
        print(f"FlapLab: cannot listen on {options.host}:{options.port}: "
              f"{err.strerror or err} (is another FlapLab or server on that port?)",
              file=sys.stderr)
        return 1
    port = probe.getsockname()[1]
    url = lab_url(probe.getsockname()[0], port, list(options.allowed_host))
    directory = tempfile.mkdtemp(prefix="flaplab-workers-")   # mode 0700
    secret = secrets.token_urlsafe(32)
    # One room-id key for every worker and its restarts: an id made before a restart is still
    # known as the lab's (a lost room, not a stranger's guess).
    env = {**os.environ, SECRET_ENV: secret,
           "FLAPLAB_ROOM_SECRET": os.environ.get("FLAPLAB_ROOM_SECRET") or secrets.token_hex(32)}
    if options.review:
        env[EDITOR_ENV] = secrets.token_urlsafe(24)
    workers = [Worker(k, os.path.join(directory, f"w{k}.sock"), [])
               for k in range(options.workers)]
    for w in workers:
        w.argv = worker_argv(w.index, w.address, directory, url, options)
    stack = contextlib.ExitStack()
    stack.callback(shutil.rmtree, directory, True)
    stopping = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stopping.set())
    try:
        with stack:
            for w in workers:
                _start(w, env)
                stack.callback(_stop, w)
            if not _all_ready(workers, secret, stopping):
                return 0 if stopping.is_set() else 1
            conf = os.path.join(directory, "nginx.conf")
            Path(conf).write_text(nginx_config(ProxyConfig(
                listen=_listen(probe), workers=tuple(f"unix:{w.address}" for w in workers),
                secret=secret, directory=directory, review=options.review,
                max_connections=4 * options.max_viewers + 256, user=_nginx_user())))
            probe.close()
            proxy = subprocess.Popen([nginx, "-c", conf, "-p", directory, "-e", "stderr"],
                                     preexec_fn=_die_with_parent)
            stack.callback(_stop_proc, proxy)
            if not _port_answers(options.host, port, proxy):
                print(f"FlapLab: nginx could not listen on {options.host}:{port} (see its "
                      "message above)", file=sys.stderr)
                return 1
            _banner(url, options, workers, secret, env.get(EDITOR_ENV))
            return _watch(workers, proxy, env, secret, stopping)
    finally:
        probe.close()


def _listen(sock: socket.socket) -> str:
    host, port = sock.getsockname()[:2]
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


def _nginx_user() -> str | None:
    """nginx started as root drops its workers to another user, which could not enter the
    0700 directory: then they run as this same user."""
    if os.geteuid() != 0:
        return None
    import pwd

    return pwd.getpwuid(os.geteuid()).pw_name


def process_tree(pid: int) -> list[int]:
    """`pid` and its descendants (Linux /proc): the launcher, its workers and nginx."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            with contextlib.suppress(OSError):
                ppid = int((entry / "stat").read_text().rpartition(")")[2].split()[1])
                children.setdefault(ppid, []).append(int(entry.name))
    out, todo = [], [pid]
    while todo:
        out.append(todo.pop())
        todo += children.get(out[-1], [])
    return out


def _die_with_parent() -> None:
    """In the child: get SIGTERM when the launcher dies, however it dies (Linux)."""
    with contextlib.suppress(Exception):
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG


def _start(w: Worker, env: dict) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(w.address)
    w.proc = subprocess.Popen(w.argv + ["--generation", str(w.restarts)], env=env,
                              preexec_fn=_die_with_parent)
    w.started = time.monotonic()


def _stop(w: Worker) -> None:
    if w.proc is not None:
        _stop_proc(w.proc)


def _stop_proc(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _all_ready(workers: list[Worker], secret: str, stopping: threading.Event) -> bool:
    deadline = time.monotonic() + READY_TIMEOUT_S
    pending = list(workers)
    while pending and time.monotonic() < deadline and not stopping.is_set():
        for w in list(pending):
            if w.proc.poll() is not None:
                print(f"FlapLab: worker {w.index} exited at start (code {w.proc.returncode})",
                      file=sys.stderr)
                return False
            if worker_health(w.address, secret) == 200:
                pending.remove(w)
        time.sleep(0.1)
    if pending and not stopping.is_set():
        print("FlapLab: the workers did not start in time", file=sys.stderr)
    return not pending


def worker_health(address: str, secret: str) -> int | None:
    """The status of `GET /api/health` on a worker's Unix socket (None: no answer)."""
    head = worker_head(address, secret, "/api/health")
    try:
        return int(head.split()[1])
    except (ValueError, IndexError):
        return None


def worker_head(address: str, secret: str, path: str, timeout: float = 2.0) -> str:
    """The status line and headers of `GET path` on a worker's Unix socket ("" if none)."""
    request = (f"GET {path} HTTP/1.1\r\nHost: localhost\r\n{SECRET_HEADER}: {secret}\r\n"
               "Connection: close\r\n\r\n").encode()
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
            s.settimeout(timeout)
            s.connect(address)
            s.sendall(request)
            return s.recv(4096).decode("latin-1").partition("\r\n\r\n")[0]
    except OSError:
        return ""


def _port_answers(host: str, port: int, proxy: subprocess.Popen) -> bool:
    # Where to *connect* to see nginx listening (it binds what --host says, default
    # 127.0.0.1): a wildcard bind is reached on the loopback address of its family.
    target = "127.0.0.1" if host in ("0.0.0.0", "") else "::1" if host == "::" else host
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline and proxy.poll() is None:
        with contextlib.suppress(OSError), socket.create_connection((target, port), 0.5):
            return True
        time.sleep(0.05)
    return False


def _banner(url: str, options, workers: list[Worker], secret: str,
            token: str | None) -> None:
    print(f"FlapLab is running with {len(workers)} workers behind nginx: open {url}  "
          f"(a room of its own for each browser; about {url}about, API docs {url}docs)")
    print(f"  limits in all: {options.max_rooms} rooms, {options.max_viewers} viewer pages "
          f"(each worker its share); {options.max_viewers_per_room} pages per room")
    if token is not None:
        head = worker_head(workers[0].address, secret, "/")    # redirects to the room
        found = re.search(r"(?im)^location: (/r/[^/\s]+/)", head)
        viewer = url.rstrip("/") + (found.group(1) if found else "/")
        print("Review mode: only the editor can change the design; everyone else follows.")
        print(f"  editor link (keep it to yourself): {viewer}?editor={token}")
        print(f"  viewer link (share this):          {viewer}")
    print("Press Ctrl-C to stop.", flush=True)


def _watch(workers: list[Worker], proxy: subprocess.Popen, env: dict, secret: str,
           stopping: threading.Event) -> int:
    """Restart dead workers until stopped; nginx dying ends the launch."""
    while not stopping.wait(WATCH_EVERY_S):
        if proxy.poll() is not None:
            print(f"FlapLab: nginx stopped (code {proxy.returncode}); stopping the workers",
                  file=sys.stderr)
            return 1
        for w in workers:
            if w.proc.poll() is not None:
                _restart(w, env, stopping)
    print("FlapLab stopped.", flush=True)
    return 0


def _restart(w: Worker, env: dict, stopping: threading.Event) -> None:
    quick = time.monotonic() - w.started < 10.0
    print(f"FlapLab: worker {w.index} stopped (code {w.proc.returncode}); starting it again "
          "(the rooms it held are lost; their pages offer a copy of their design)",
          file=sys.stderr, flush=True)
    if quick and stopping.wait(min(30.0, 2.0 ** min(w.restarts, 5))):
        return           # it keeps dying at start: back off
    w.restarts += 1
    _start(w, env)


# ---------------------------------------------------------------- the worker


def serve_worker(args: argparse.Namespace) -> int:
    """One worker: FlapLab's service on a Unix socket (or TCP), behind the proxy only."""
    from .kinematics import PRESETS
    from .rooms import RoomRegistry, new_token
    from .server import bind_socket, serve, viewer_factory
    from .turn_recorder import TurnRecorder
    from .web.doors import allowed_hosts
    from .web.proxy_door import Journal, ProxyDoor

    secret = os.environ.get(SECRET_ENV) or (Path(args.secret_file).read_text().strip()
                                            if args.secret_file else "")
    if not secret:
        print(f"FlapLab worker: no secret ({SECRET_ENV} or --secret-file)", file=sys.stderr)
        return 2
    journal = Journal(Path(args.state_dir) / f"w{args.index}", restarted=args.generation > 0)
    recorder = TurnRecorder()
    rooms = RoomRegistry(PRESETS[args.preset],
                         open_face=journal.faces(viewer_factory(args.url, recorder)),
                         max_rooms=args.max_rooms + 1,     # + its default room (pinned)
                         idle_s=args.idle_minutes * 60.0, id_prefix=prefix_of(args.index))
    if args.listen.startswith("/"):
        sock = _unix_socket(args.listen)
    else:
        host, _, port = args.listen.rpartition(":")
        sock = bind_socket(host.strip("[]"), int(port))
    hosts = allowed_hosts(args.bound, args.allowed_host)
    try:
        token = os.environ.get(EDITOR_ENV) if args.index == 0 else None
        rooms.open_default(editor_token=(token or new_token()) if args.review else None)
        serve(rooms, sock, args.url, recorder, hosts, args.review, args.max_viewers,
              args.max_viewers_per_room,
              wrap=lambda app: ProxyDoor(app, secret, journal, rooms))
    finally:
        journal.close()
        rooms.close_all()
        recorder.close()
        sock.close()
    return 0


def _unix_socket(path: str) -> socket.socket:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(path)
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    old = os.umask(0o177)
    try:
        sock.bind(path)        # srw------- in a 0700 directory
    finally:
        os.umask(old)
    sock.listen(512)
    return sock


def worker_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m app.workers", description=(
        "One FlapLab worker behind a reverse proxy (docs/deploying.md); `python -m app "
        "--workers N` starts them for you."))
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("serve", help="serve one worker")
    s.add_argument("--index", type=int, required=True, help="this worker's number (0: the "
                   "one with the default room)")
    s.add_argument("--listen", required=True, help="a Unix socket path, or HOST:PORT")
    s.add_argument("--url", required=True, help="the public URL (the proxy's), for links")
    s.add_argument("--secret-file", help=f"file with the proxy's secret (else ${SECRET_ENV})")
    s.add_argument("--state-dir", default=tempfile.gettempdir(),
                   help="where the rooms' designs are journaled (a restart reads it)")
    s.add_argument("--bound", default=None, help="the public address the proxy listens on")
    s.add_argument("--allowed-host", action="append", default=[], metavar="NAME")
    s.add_argument("--preset", default="paper-prototype")
    s.add_argument("--review", action="store_true")
    s.add_argument("--idle-minutes", type=float, default=15.0)
    s.add_argument("--max-rooms", type=int, default=16)
    s.add_argument("--max-viewers", type=int, default=40)
    s.add_argument("--max-viewers-per-room", type=int, default=40)
    s.add_argument("--generation", type=int, default=0, help="how often it was restarted")
    s.set_defaults(run=serve_worker)
    c = sub.add_parser("config", help="print the http {} part of nginx's config for workers "
                       "at these addresses (for a system nginx: docs/deploying.md)")
    c.add_argument("--listen", default="443", help="nginx's listen address (default 443)")
    c.add_argument("--secret", required=True, help="the secret nginx adds (the workers' "
                   "--secret-file holds the same)")
    c.add_argument("--tls", nargs=2, metavar=("CERT", "KEY"), help="TLS at the proxy")
    c.add_argument("--server-name", action="append", default=[], metavar="NAME")
    c.add_argument("--review", action="store_true")
    c.add_argument("worker", nargs="+", help="unix:/path or HOST:PORT, worker 0 first")
    c.set_defaults(run=_print_config)
    return p


def _print_config(a: argparse.Namespace) -> int:
    print(CONFIG_HEAD + nginx_config(ProxyConfig(
        a.listen, tuple(a.worker), a.secret, review=a.review,
        tls=tuple(a.tls) if a.tls else None, server_names=tuple(a.server_name))), end="")
    return 0


CONFIG_HEAD = ("# FlapLab behind nginx: made by `python -m app.workers config` "
               "(docs/deploying.md).\n# Goes inside http {} (e.g. /etc/nginx/conf.d/flaplab.conf)."
               "\n\n")


def main(argv: Sequence[str] | None = None) -> int:
    args = worker_parser().parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    raise SystemExit(main())

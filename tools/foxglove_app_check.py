#!/usr/bin/env python3
"""Check the live view with Foxglove's own client libraries: the app's part, played by
``tools/foxglove_app_client`` (Node.js), against the real system on 127.0.0.1.

The Foxglove app itself cannot run here (no screen, no network beyond the package
registries). This runs the code the app runs for a live connection, from npm:
@foxglove/ws-protocol (the WebSocket protocol), @foxglove/rosmsg (every advertised ros2msg
schema), @foxglove/rosmsg2-serialization (the cdr payloads), protobufjs (the FrameTransforms
on /tf) and @foxglove/schemas (their published fields). Steps:

1. ``npm ci`` in tools/foxglove_app_client (once per package-lock.json; quiet);
2. ``lwa4 demo --live --port P`` with P a free port on 127.0.0.1 (its own session);
3. ``node check.js``: it subscribes to every topic the layout's panels use (and /joint_states),
   waits for each one's first message (the server subscribes on DDS only then), watches
   ``--seconds`` s more, decodes what arrives and prints a JSON summary;
4. one verdict line per layout panel (and for the channels), judged here from that summary;
5. the demo is stopped (Ctrl-C, as a user would), whatever happened.

    .venv/bin/python tools/foxglove_app_check.py [--seconds 10] [--json out.json | --json -]

Exit code 0: every verdict PASS; 1: a verdict FAIL (or the system did not come up);
2: no node/npm, the install failed or bad arguments. This checks a simulation's live view;
nothing here is a safety function.
"""

from __future__ import annotations

import argparse
import hashlib
import ipaddress
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CLIENT_DIR = Path(__file__).resolve().parent / "foxglove_app_client"
INSTALL_STAMP = "node_modules/.lwa4-package-lock.sha256"
EXTRA_TOPICS = ("/joint_states",)        # beside the layout's: the arm's source stream
START_TIMEOUT_S = 90.0                   # the demo's address and layout lines within this
STOP_TIMEOUT_S = 30.0                    # each stop signal's grace period
NPM_TIMEOUT_S = 300.0
MIN_MESSAGES = 5                         # per panel topic within the window (markers: 10 Hz)
EXACT = 1e-9                             # m / rad: what the URDF layer draws vs the URDF
MOVED_RAD = 1e-3                         # a revolute joint whose frame turned this far moved
STAMP_SLACK_S = 1.0                      # newest marker stamp vs newest transform stamp
RECEIVE_SLACK_S = 5.0                    # |client clock - log time|: plots use receive time
# CDR readers ignore bytes after the last field. Up to 3 are the writer's 4-byte padding, and
# rclpy's serialize_message (rmw_fastrtps: what the controller's templates and the raw
# publishes carry) leaves 8 bytes, not initialised, after the data; more means the schema
# does not describe the payload.
TRAILING_SLACK_BYTES = 11


class CheckError(Exception):
    """The check could not run (exit code 2) or the system did not come up (1)."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code


# --------------------------------------------------------------------------- setting up

def tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise CheckError(f"{name} is not on PATH (Node.js 18 or newer and npm are needed)")
    return path


def _lock_digest() -> str:
    return hashlib.sha256((CLIENT_DIR / "package-lock.json").read_bytes()).hexdigest()


def needs_install() -> bool:
    """True unless node_modules was installed (by ``install_client``) from this lock file."""
    stamp = CLIENT_DIR / INSTALL_STAMP
    return not (stamp.is_file() and stamp.read_text().strip() == _lock_digest())


def install_client(npm: str) -> bool:
    """``npm ci`` (quiet, no install scripts) if ``needs_install()``; True if it ran."""
    if not needs_install():
        return False
    command = [npm, "ci", "--no-audit", "--no-fund", "--ignore-scripts", "--loglevel=error"]
    try:
        done = subprocess.run(command, cwd=CLIENT_DIR, capture_output=True, text=True,
                              timeout=NPM_TIMEOUT_S, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        raise CheckError(f"npm ci in {CLIENT_DIR} took more than {NPM_TIMEOUT_S:g} s") from None
    if done.returncode != 0:
        tail = " | ".join((done.stderr or done.stdout).strip().splitlines()[-3:])
        raise CheckError(f"npm ci in {CLIENT_DIR} failed (exit {done.returncode}): {tail}")
    (CLIENT_DIR / INSTALL_STAMP).write_text(_lock_digest() + "\n")
    return True


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


# --------------------------------------------------------------------------- the system

class LiveDemo:
    """``lwa4 demo --live`` in its own session; ``stop()`` is Ctrl-C, then SIGTERM, SIGKILL."""

    def __init__(self, port: int, duration: float, work: Path, env: dict | None = None):
        from lwa4_posture_control.app.processes import find_executable
        self.log = work / "demo.out"
        command = [find_executable("lwa4"), "demo", "--live", "--port", str(port),
                   "--duration", f"{duration:g}", "--out", str(work / "live")]
        with open(self.log, "wb") as out:
            self.popen = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=out,
                                          stderr=subprocess.STDOUT, start_new_session=True,
                                          env=env)

    def text(self) -> str:
        return self.log.read_text(errors="replace")

    def tail(self, lines: int = 15) -> str:
        return "\n".join(self.text().splitlines()[-lines:])

    def wait_for_address(self, timeout: float) -> tuple[str, str]:
        """(ws:// address, layout path) from the demo's lines (bounded)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            url = layout = None
            for line in self.text().splitlines():
                words = line.split()
                if words[:1] == ["open"] and len(words) > 1 and words[1].startswith("ws://"):
                    url = words[1]
                if words[:1] == ["layout:"] and len(words) > 1:
                    layout = words[1]
            if url and layout:
                return url, layout
            if self.popen.poll() is not None:
                raise CheckError(f"lwa4 demo --live exited (code {self.popen.returncode}):\n"
                                 f"{self.tail()}", 1)
            time.sleep(0.1)
        raise CheckError(f"lwa4 demo --live printed no address within {timeout:g} s:\n"
                         f"{self.tail()}", 1)

    def stop(self) -> int | None:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if self.popen.poll() is not None:
                break
            try:
                os.killpg(self.popen.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.popen.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                continue
        return self.popen.returncode


def run_client(node: str, url: str, layout: Path, seconds: float) -> dict:
    command = [node, str(CLIENT_DIR / "check.js"), "--url", url, "--layout", str(layout),
               "--seconds", f"{seconds:g}"]
    for topic in EXTRA_TOPICS:
        command += ["--also", topic]
    try:
        done = subprocess.run(command, cwd=CLIENT_DIR, capture_output=True, text=True,
                              timeout=seconds + 90.0, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        raise CheckError(f"the Foxglove client did not finish within {seconds + 90:g} s", 1) \
            from None
    if done.returncode != 0:
        raise CheckError(f"the Foxglove client failed (exit {done.returncode}): "
                         f"{done.stderr.strip()}", 1)
    try:
        return json.loads(done.stdout)
    except json.JSONDecodeError as exc:
        raise CheckError(f"the Foxglove client printed no JSON summary ({exc})", 1) from None


# --------------------------------------------------------------------------- verdicts

def _range_text(stats: dict | None) -> str:
    if not stats or stats.get("min") is None:
        return "no values"
    return f"{stats['min']:.4g} … {stats['max']:.4g}"


def path_problems(entry: dict) -> list[str]:
    """What keeps one message path of a panel from showing (empty: it shows)."""
    problems = []
    if entry["syntax_error"]:
        return [f"{entry['path']}: {entry['syntax_error']}"]
    if not entry["advertised"]:
        return [f"{entry['path']}: {entry['topic']} is not advertised"]
    if entry["schema_error"]:
        problems.append(f"{entry['path']}: not in the schema ({entry['schema_error']})")
    if entry["messages"] < MIN_MESSAGES:
        problems.append(f"{entry['path']}: {entry['messages']} messages (< {MIN_MESSAGES})")
    if entry["unresolved"] or entry["not_numeric"] or entry["resolved"] != entry["messages"]:
        problems.append(f"{entry['path']}: resolves in {entry['resolved']} of "
                        f"{entry['messages']} messages")
    if entry["range"] and entry["range"]["non_finite"]:
        problems.append(f"{entry['path']}: {entry['range']['non_finite']} non-finite values")
    if entry["label"] is not None and entry["names"]:
        # a named vector: the series' label must name the element the path reads
        label_name = entry["label"].split(":")[0].strip()
        if entry["names"] != [label_name]:
            problems.append(f"{entry['path']}: the messages name it {entry['names']}, the "
                            f"label says {label_name!r}")
    return problems


def arm_problems(summary: dict, panel: dict) -> list[str]:
    """What keeps the 3D panel from drawing the arm moving with its URDF (empty: it does)."""
    arm, channels = summary["arm"], summary["channels"]
    urdf = arm["urdf"]
    if not urdf["parsed"]:
        return [f"/robot_description does not parse as URDF: {urdf['error']}"]
    problems = []
    if not panel["transform_channels"]:
        problems.append("no transform channel advertised")
    if arm["links_without_transform"]:
        problems.append(f"links without a transform: {arm['links_without_transform']}")
    if arm["transform_children_not_in_urdf"]:
        problems.append(f"frames not in the URDF: {arm['transform_children_not_in_urdf']}")
    if not arm["follow_frame_in_urdf"]:
        problems.append(f"display frame {arm['follow_frame']} is not a URDF link")
    moved = []
    for joint in arm["joints"]:
        if not joint["transform"]:
            problems.append(f"{joint['name']}: no transform {joint['parent']} -> {joint['child']}")
            continue
        if joint["max_origin_error_m"] > EXACT or joint["max_off_axis"] > 1e-6:
            problems.append(f"{joint['name']}: frame off the URDF's joint (origin "
                            f"{joint['max_origin_error_m']:.3g} m, off-axis "
                            f"{joint['max_off_axis']:.3g})")
        if joint["type"] in ("revolute", "continuous"):
            compared = joint["angle_vs_joint_states"]
            if not compared["compared"]:
                problems.append(f"{joint['name']}: no joint state with a transform's stamp")
            elif compared["max_error_rad"] > EXACT:
                problems.append(f"{joint['name']}: frame angle differs from /joint_states by "
                                f"{compared['max_error_rad']:.3g} rad")
            span = joint["angle_range_rad"]
            if span["count"] and span["max"] - span["min"] > MOVED_RAD:
                moved.append(joint["name"])
    if not moved:
        problems.append(f"no link frame turned more than {MOVED_RAD:g} rad: the arm does not move")
    frames = set(urdf["links"])
    tf_stamps = [t["stamp_s"] for t in arm["transforms"] if t["stamp_s"]["count"]]
    for topic in panel["topics"]:
        channel = channels.get(topic)
        extra = set(channel["frame_ids"]) - frames if channel else set()
        if extra:
            problems.append(f"{topic}: frames {sorted(extra)} are not in the transform tree")
        stamps = channel["header_stamp_s"] if channel else None
        # the newest of each: the first ones depend on when DDS matched each subscription
        if tf_stamps and stamps and stamps["count"] and \
                abs(stamps["max"] - max(s["max"] for s in tf_stamps)) > STAMP_SLACK_S:
            problems.append(f"{topic}: newest stamp {stamps['max']:.3f} s, the transforms' "
                            f"{max(s['max'] for s in tf_stamps):.3f} s: not one clock")
    if urdf["meshes"]:
        problems.append(f"mesh visuals need assets the server does not serve: {urdf['meshes']}")
    return problems


def panel_verdicts(summary: dict) -> dict:
    """``{panel id: (ok, text)}`` for every panel of the layout (Tabs after their children)."""
    verdicts = {}
    panels = summary["panels"]
    for pid, panel in panels.items():
        problems, shown = [], []
        for topic, seen in panel["topics"].items():
            if not seen["advertised"]:
                problems.append(f"{topic} is not advertised")
            elif not seen["schema_parsed"]:
                problems.append(f"{topic}: schema does not parse")
            elif seen["messages"] < (1 if topic == "/robot_description" else MIN_MESSAGES):
                problems.append(f"{topic}: {seen['messages']} messages")
        for entry in panel["paths"]:
            problems += path_problems(entry)
            names = f" ({entry['names'][0]})" if entry["names"] else ""
            shown.append(f"{entry['path']}{names} {entry['resolved']}/{entry['messages']}"
                         + (f" [{_range_text(entry['range'])}]" if entry["range"]
                            and entry["range"]["count"] else ""))
        if panel["kind"] == "3D":
            problems += arm_problems(summary, panel)
            moving = [j["name"] for j in summary["arm"]["joints"] if j["angle_range_rad"]
                      and j["angle_range_rad"]["count"]
                      and j["angle_range_rad"]["max"] - j["angle_range_rad"]["min"] > MOVED_RAD]
            shown.append(f"{len(summary['arm']['urdf'].get('links', []))} URDF links framed by "
                         f"{', '.join(panel['transform_channels']) or 'nothing'}; moving: "
                         f"{len(moving)} joints; "
                         + ", ".join(f"{t} {s['messages']} msgs" for t, s in
                                     panel["topics"].items()))
        verdicts[pid] = [not problems, "; ".join(problems) if problems else "; ".join(shown)]
    for pid, panel in panels.items():
        if panel["kind"] == "Tab":
            failed = [c for c in panel["children"] if c not in verdicts or not verdicts[c][0]]
            verdicts[pid] = [not failed, f"tabs {', '.join(panel['children'])}"
                             + (f"; failing: {failed}" if failed else "")]
    return verdicts


def channel_verdict(summary: dict) -> tuple[bool, str]:
    """Every advertised schema parses; every subscribed channel decodes cleanly in order."""
    problems = []
    for topic, channel in summary["channels"].items():
        if not channel["schema_parsed"]:
            problems.append(f"{topic}: {channel['schema_error']}")
        if channel["schema_fields_missing"]:
            problems.append(f"{topic}: schema lacks {channel['schema_fields_missing']}")
        if channel["decode_errors"]:
            problems.append(f"{topic}: decode errors {channel['decode_errors']}")
        if channel["trailing_bytes"]["max_bytes"] > TRAILING_SLACK_BYTES:
            problems.append(f"{topic}: up to {channel['trailing_bytes']['max_bytes']} bytes past "
                            "the schema's last field (the schema does not describe the payload)")
        if channel["log_time_backwards"]:
            problems.append(f"{topic}: log time went backwards {channel['log_time_backwards']}x")
        offset = channel["receive_minus_log_time_s"]
        if channel["subscribed"] and topic != "/robot_description" and offset["count"] and \
                max(abs(offset["min"]), abs(offset["max"])) > RECEIVE_SLACK_S:
            problems.append(f"{topic}: log time {_range_text(offset)} s off the client's clock")
    parsed = sum(c["schema_parsed"] for c in summary["channels"].values())
    decoded = sum(c["messages"] for c in summary["channels"].values())
    return (not problems, "; ".join(problems) if problems else
            f"{parsed}/{len(summary['channels'])} schemas parse, {decoded} messages decoded")


def report(summary: dict) -> tuple[bool, list[str]]:
    """The verdict lines, and whether all pass (also stored in ``summary['verdicts']``)."""
    lines = []
    libraries = ", ".join(f"{k} {v}" for k, v in summary["libraries"].items())
    lines.append(f"Foxglove client libraries: {libraries}")
    for offer, result in summary["subprotocols"].items():
        lines.append(f"offering {offer}: " + (f"accepted ({result['negotiated']})"
                                               if result["accepted"]
                                               else f"refused ({result['reason']})"))
    info = summary["server_info"] or {}
    lines.append(f"server {info.get('name')} ({(info.get('metadata') or {}).get('fg-library')}),"
                 f" capabilities {info.get('capabilities')}")
    verdicts = panel_verdicts(summary)
    verdicts["channels"] = list(channel_verdict(summary))
    firsts = {t: c["first_message_after_subscribe_s"] for t, c in summary["channels"].items()
              if c["subscribed"] and c["first_message_after_subscribe_s"] is not None}
    slowest = max(firsts, key=firsts.get) if firsts else None
    lines.append(f"first message on every subscribed channel after "
                 f"{summary['first_messages_after_s']:.2f} s"
                 + (f" (slowest {slowest})" if slowest else "")
                 + (f"; silent: {summary['silent_at_window_start']}"
                    if summary["silent_at_window_start"] else ""))
    joint_states = summary["channels"].get("/joint_states", {}).get("messages", 0)
    lines.append(f"/joint_states: {joint_states} messages decoded (window {summary['seconds']:g}"
                 " s after the first messages)")
    for pid, (ok, text) in verdicts.items():
        lines.append(f"{'PASS' if ok else 'FAIL'} {pid}: {text}")
    summary["verdicts"] = verdicts
    return all(ok for ok, _ in verdicts.values()), lines


# --------------------------------------------------------------------------- main

def _loopback_url(url: str) -> bool:
    from urllib.parse import urlsplit
    try:
        parts = urlsplit(url)
        host, _ = parts.hostname, parts.port       # a bad port raises ValueError
    except ValueError:
        return False
    if parts.scheme != "ws" or not host:
        return False
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog="foxglove_app_check",
        description="Play the Foxglove app's part (Foxglove's npm client libraries) against "
                    "lwa4 demo --live on 127.0.0.1 and judge every panel of the layout.")
    parser.add_argument("--seconds", type=float, default=10.0,
                        help="how long the client watches (default 10 s)")
    parser.add_argument("--layout", type=Path, default=None,
                        help="layout file (default: the one lwa4 demo --live prints)")
    parser.add_argument("--json", type=Path, default=None,
                        help="write the client's JSON summary with the verdicts to this file "
                             "(- : print it before the verdict lines)")
    parser.add_argument("--url", default=None,
                        help="watch a server that is already running instead of starting the "
                             "demo (e.g. ws://127.0.0.1:8765)")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.seconds) and 0 < args.seconds <= 600):
        parser.error(f"--seconds must be in (0, 600], got {args.seconds:g}")
    if args.url is not None and not _loopback_url(args.url):
        parser.error(f"--url {args.url}: give a ws:// address on this machine "
                     "(ws://127.0.0.1:PORT); this check reaches no other host")
    if args.layout is not None and not args.layout.is_file():
        parser.error(f"--layout {args.layout}: no such file")
    return args


def check(args) -> tuple[bool, list[str], dict]:
    node, npm = tool("node"), tool("npm")
    if install_client(npm):
        print("foxglove_app_check: installed the client libraries (npm ci)", flush=True)
    demo = None
    try:
        if args.url is None:
            work = Path(tempfile.mkdtemp(prefix="lwa4-foxglove-check-"))
            # a bound on the run if this process dies without stopping it
            demo = LiveDemo(free_port(), args.seconds + 120.0, work)
            url, layout = demo.wait_for_address(START_TIMEOUT_S)
        else:
            from lwa4_posture_control import resources
            url, layout = args.url, resources.config_path("foxglove_layout.json")
        summary = run_client(node, url, args.layout or Path(layout), args.seconds)
    finally:
        if demo is not None:
            code = demo.stop()
            if code not in (0, None):
                print(f"foxglove_app_check: lwa4 demo --live exited with {code}:\n"
                      f"{demo.tail()}", file=sys.stderr)
    ok, lines = report(summary)
    return ok, lines, summary


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        ok, lines, summary = check(args)
    except CheckError as exc:
        print(f"foxglove_app_check: error: {exc}", file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:   # the demo was stopped on the way out (check's finally)
        print("foxglove_app_check: interrupted", file=sys.stderr)
        return 130
    if args.json == Path("-"):
        print(json.dumps(summary, indent=1))
    elif args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(summary, indent=1) + "\n")
    print("\n".join(lines))
    print(f"foxglove_app_check: {'every panel PASS' if ok else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

"""`run --live`: the trial served to a Foxglove WebSocket client."""

from __future__ import annotations

import asyncio
import json
import os
import re
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).parents[1]


async def subscribe_all(
    url: str, timeout_s: float = 20.0
) -> tuple[dict[int, dict], dict[str, bytes]]:
    """Connect as Foxglove does, subscribe to every advertised channel, and return the channels
    and the first payload of each."""
    from websockets.asyncio.client import connect

    channels: dict[int, dict] = {}
    first: dict[str, bytes] = {}
    async with connect(url, subprotocols=["foxglove.sdk.v1"], close_timeout=0.5) as ws:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and (not channels or len(first) < len(channels)):
            m = await asyncio.wait_for(ws.recv(), timeout=deadline - time.monotonic())
            if isinstance(m, str):
                msg = json.loads(m)
                if msg["op"] == "advertise":
                    new = {c["id"]: c for c in msg["channels"]}
                    channels |= new
                    subs = [{"id": i, "channelId": i} for i in new]
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif m[0] == 1:  # message data: opcode, subscription id, log time, payload
                (sub,) = struct.unpack_from("<I", m, 1)
                first.setdefault(channels[sub]["topic"], bytes(m[13:]))
    return channels, first


def test_live_view_serves_every_channel_to_a_foxglove_client():
    """Port 0, a Foxglove-subprotocol client: every channel advertised, a message on each."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-c", "from cli.main import main; main()", "run", "s1", "-r", "situation_aware",
           "--live", "--port", "0", "--speed", "20", "--json"]  # fmt: skip
    proc = subprocess.Popen(
        cmd, env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        line = proc.stderr.readline()
        url = re.search(r"ws://127\.0\.0\.1:\d+", line)
        assert url, line
        channels, first = asyncio.run(subscribe_all(url.group(0)))
        proc.send_signal(signal.SIGINT)  # Ctrl-C ends it cleanly
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    topics = {c["topic"]: c for c in channels.values()}
    expected = {f"/{r}/{t}" for r in ("r1", "r2") for t in ("odom", "cmd_vel", "cmd_vel_requested")}
    expected |= {
        "/tf",
        "/sa_rules/site",
        "/sa_rules/decisions",
        "/sa_rules/decision_text",
        "/sa_rules/scene",
    }
    assert set(topics) == expected and set(first) == expected
    assert topics["/r1/cmd_vel"]["schemaName"] == "geometry_msgs/msg/TwistStamped"
    from interop.messages import typestore

    odom = typestore().deserialize_cdr(first["/r1/odom"], "nav_msgs/msg/Odometry")
    assert odom.child_frame_id == "r1/base_link"
    decision = json.loads(
        typestore().deserialize_cdr(first["/sa_rules/decisions"], "std_msgs/msg/String").data
    )
    assert decision["type"] == "tick" and decision["robot"] in ("r1", "r2")
    assert proc.returncode == 0, err
    assert "live view closed" in err and json.loads(out)["success"]


def test_shipped_foxglove_layout_names_only_topics_we_publish():
    """docs/foxglove_layout.json (built with foxglove.layouts) reads our topics and no others."""
    layout = json.loads((ROOT / "docs" / "foxglove_layout.json").read_text())
    text = json.dumps(layout)
    named = set(re.findall(r'"(/[a-z0-9_/]+?)(?:\.[a-z_.]+)?"', text))
    ours = {f"/{r}/{t}" for r in ("r1", "r2") for t in ("odom", "cmd_vel", "cmd_vel_requested")}
    ours |= {
        "/tf",
        "/sa_rules/site",
        "/sa_rules/decisions",
        "/sa_rules/decision_text",
        "/sa_rules/scene",
        "/map",  # a site's Nav2 map
    }
    assert layout["version"] == 1 and named and named <= ours

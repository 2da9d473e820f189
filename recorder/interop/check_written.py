#!/usr/bin/env python3
"""Check that an episode written by dynamac-recorder is readable by third-party tools.

Usage: check_written.py EPISODE.mcap EXPECTED.json

EXPECTED.json (written by the Rust test) holds, per topic, the type and the messages in stamp
order: PoseStamped -> {"stamp_ns", "p": [x, y, z], "q": [x, y, z, w]}, JointState ->
{"stamp_ns", "name", "position"}, TFMessage -> {"stamp_ns", "child", "parent", "p", "q"},
Image -> {"stamp_ns", "frame", "height", "width", "encoding", "is_bigendian", "step", "sha256"}
(of the pixel bytes), CompressedImage -> {"stamp_ns", "frame", "format", "sha256"}.

Checks, each printed as a line "ok: ..." or "FAIL: ...":
  * Foxglove's `mcap`: header profile ros2, schemas ros2msg, channels cdr with
    offered_qos_profiles, metadata records dynamac_episode and rosbag2 (whose
    serialized_metadata is valid YAML listing every topic with the right count);
  * `mcap-ros2-support`: every message decodes and equals the expected values to 1e-12;
  * `rosbags` (rosbags.highlevel.AnyReader on the .mcap file): connections with the right
    types and QoS, every message deserializes and equals the expected values to 1e-12.
Exit status 0 only if every check passed.
"""
import hashlib
import json
import sys
from pathlib import Path

TOL = 1e-12
failures = []


def check(cond, what):
    print(("ok: " if cond else "FAIL: ") + what)
    if not cond:
        failures.append(what)


def close(a, b):
    return len(a) == len(b) and all(abs(x - y) <= TOL for x, y in zip(a, b))


def stamp(h):
    return h.stamp.sec * 1_000_000_000 + h.stamp.nanosec


def records(msg, msgtype):
    """Flatten a decoded message (either library's object model) into expected-style dicts."""
    if msgtype.endswith("PoseStamped"):
        p, q = msg.pose.position, msg.pose.orientation
        return [{"stamp_ns": stamp(msg.header), "p": [p.x, p.y, p.z], "q": [q.x, q.y, q.z, q.w]}]
    if msgtype.endswith("CompressedImage"):
        return [{"stamp_ns": stamp(msg.header), "frame": msg.header.frame_id, "format": msg.format,
                 "sha256": hashlib.sha256(bytes(msg.data)).hexdigest()}]
    if msgtype.endswith("Image"):
        return [{"stamp_ns": stamp(msg.header), "frame": msg.header.frame_id, "height": msg.height,
                 "width": msg.width, "encoding": msg.encoding, "is_bigendian": msg.is_bigendian,
                 "step": msg.step, "sha256": hashlib.sha256(bytes(msg.data)).hexdigest()}]
    if msgtype.endswith("JointState"):
        return [{"stamp_ns": stamp(msg.header), "name": list(msg.name), "position": [float(x) for x in msg.position]}]
    out = []
    for t in msg.transforms:
        tr, r = t.transform.translation, t.transform.rotation
        out.append({"stamp_ns": stamp(t.header), "child": t.child_frame_id, "parent": t.header.frame_id,
                    "p": [tr.x, tr.y, tr.z], "q": [r.x, r.y, r.z, r.w]})
    return out


def same(got, want):
    if got["stamp_ns"] != want["stamp_ns"]:
        return False
    if "sha256" in want:
        return got == want
    if "position" in want:
        return got["name"] == want["name"] and close(got["position"], want["position"])
    if "child" in want and (got.get("child") != want["child"] or got.get("parent") != want["parent"]):
        return False
    return close(got["p"], want["p"]) and close(got["q"], want["q"])


def compare(lib, decoded, expected):
    for topic, spec in expected["topics"].items():
        got = decoded.get(topic, [])
        want = spec["messages"]
        check(len(got) == len(want), f"{lib}: {topic}: {len(got)} messages decoded, {len(want)} expected")
        bad = [i for i, (g, w) in enumerate(zip(got, want)) if not same(g, w)]
        check(not bad, f"{lib}: {topic}: every message equals the written one to {TOL}"
              + (f" (first mismatch at {bad[0]}: {got[bad[0]]} vs {want[bad[0]]})" if bad else ""))


def check_mcap(path, expected):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from ruamel.yaml import YAML

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        check(header.profile == "ros2", f"mcap: header profile {header.profile!r}")
        summary = reader.get_summary()
        types = {}
        for ch in summary.channels.values():
            sc = summary.schemas[ch.schema_id]
            types[ch.topic] = sc.name
            check(sc.encoding == "ros2msg", f"mcap: {ch.topic}: schema encoding {sc.encoding!r}")
            check(ch.message_encoding == "cdr", f"mcap: {ch.topic}: message encoding {ch.message_encoding!r}")
            qos = YAML(typ="safe").load(ch.metadata.get("offered_qos_profiles", ""))
            check(isinstance(qos, list) and qos and qos[0].get("reliability") == 1 and qos[0].get("durability") == 2,
                  f"mcap: {ch.topic}: offered_qos_profiles parses as a QoS list")
        for topic, spec in expected["topics"].items():
            check(types.get(topic) == spec["type"], f"mcap: {topic} has schema {spec['type']}")
        md = {m.name: m.metadata for m in reader.iter_metadata()}
        check("dynamac_episode" in md, "mcap: dynamac_episode metadata record present")
        if "dynamac_episode" in md:
            ep = md["dynamac_episode"]
            check(ep.get("task") == expected["task"], f"mcap: dynamac_episode task {ep.get('task')!r}")
            check(json.loads(ep.get("arms", "[]")) == expected["arms"], "mcap: dynamac_episode arms")
            check(ep.get("status") == "complete", "mcap: dynamac_episode status complete")
        check("rosbag2" in md, "mcap: rosbag2 metadata record present")
        if "rosbag2" in md:
            info = YAML(typ="safe").load(md["rosbag2"]["serialized_metadata"])
            counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
            for topic, spec in expected["topics"].items():
                check(counts.get(topic) == spec["count"], f"mcap: rosbag2 metadata counts {topic}")
            tq = YAML(typ="safe").load(info["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"])
            check(isinstance(tq, list) and tq[0]["history"] == 1, "mcap: rosbag2 metadata QoS is a YAML string (format 8)")
            check(info["storage_identifier"] == "mcap" and info["version"] == 8, "mcap: rosbag2 metadata version 8, mcap")

        decoded = {}
        n = 0
        for schema, channel, message, ros_msg in reader.iter_decoded_messages():
            n += 1
            decoded.setdefault(channel.topic, []).extend(records(ros_msg, schema.name))
        check(n == expected["total"], f"mcap-ros2-support: decoded {n} messages, {expected['total']} written")
    compare("mcap-ros2-support", {k: sorted(v, key=lambda r: (r["stamp_ns"], r.get("child", ""))) for k, v in decoded.items()}, expected)


def check_rosbags(path, expected):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    decoded = {}
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        by_topic = {c.topic: c for c in reader.connections}
        for topic, spec in expected["topics"].items():
            c = by_topic.get(topic)
            check(c is not None and c.msgtype == spec["type"], f"rosbags: {topic} connection of type {spec['type']}")
            if c is not None:
                qos = getattr(c.ext, "offered_qos_profiles", [])
                check(len(qos) == 1 and qos[0].depth == 10 and qos[0].reliability.name == "RELIABLE"
                      and qos[0].durability.name == "VOLATILE", f"rosbags: {topic}: QoS parsed (reliable, volatile, depth 10)")
        n = 0
        for conn, _t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            n += 1
            decoded.setdefault(conn.topic, []).extend(records(msg, conn.msgtype))
        check(n == expected["total"], f"rosbags: read {n} messages, {expected['total']} written")
    compare("rosbags", {k: sorted(v, key=lambda r: (r["stamp_ns"], r.get("child", ""))) for k, v in decoded.items()}, expected)


def main():
    path, exp_path = sys.argv[1], sys.argv[2]
    expected = json.loads(Path(exp_path).read_text())
    for topic in expected["topics"].values():
        topic["messages"].sort(key=lambda r: (r["stamp_ns"], r.get("child", "")))
    check_mcap(path, expected)
    check_rosbags(path, expected)
    print(f"{len(failures)} failed" if failures else "all interop checks passed")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()

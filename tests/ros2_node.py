"""A "ROS 2 node" for the end-to-end tests: it speaks rmw_zenoh's contract exactly as issue 23 writes
it, with eclipse-zenoh and rosbags only (no frametree code), as a zenoh peer connected to a router,
as rmw_zenoh's session configuration has it.

    python tests/ros2_node.py talk ENDPOINT DOMAIN MESSAGES_JSON [NAMESPACE]
        In NAMESPACE ("robot1": on /robot1/tf and /robot1/tf_static; none: /tf and /tf_static),
        publishes the messages whose topic is "tf_static" (advanced publisher: cache of 1, publisher
        detection, sample-miss detection with a 0.5 s sporadic heartbeat), prints "static", waits for
        a line "go" on stdin, publishes the "tf" ones, prints "done", and exits at end of input.
    python tests/ros2_node.py listen ENDPOINT DOMAIN
        Reads /tf (subscriber) and /tf_static (advanced subscriber: history with late-publisher
        detection, heartbeat recovery) after printing "ready", then prints one JSON line per sample (topic, key,
        payload and attachment in hex); a line "tokens" on stdin prints the domain's liveliness
        tokens as one JSON line; exits at end of input.

MESSAGES_JSON is a list of {"topic": "tf" or "tf_static", "transforms": [[sec, nanosec, parent,
child, [x, y, z], [qx, qy, qz, qw]], ...]}.
"""

import json
import struct
import sys
import threading
import time

import zenoh
import zenoh.ext as ext
from rosbags.typesys import Stores, get_typestore

TYPE = "tf2_msgs::msg::dds_::TFMessage_"
HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types


def key(domain, topic):
    return f"{domain}/{topic}/{TYPE}/{HASH}"


def session(endpoint):
    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"peer"')
    cfg.insert_json5("connect/endpoints", json.dumps([endpoint]))
    cfg.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("timestamping/enabled", "true")
    return zenoh.open(cfg)


def message(transforms):
    return T["tf2_msgs/msg/TFMessage"](transforms=[
        T["geometry_msgs/msg/TransformStamped"](
            header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=ns), frame_id=p),
            child_frame_id=c,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=xyz[0], y=xyz[1], z=xyz[2]),
                rotation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])))
        for sec, ns, p, c, xyz, q in transforms])


def talk(endpoint, domain, messages, namespace=""):
    s = session(endpoint)
    zid = str(s.info.zid())
    lv = s.liveliness()
    ns, within = (f"%{namespace}", f"{namespace}/") if namespace else ("%", "")
    tokens = [lv.declare_token(f"@ros2_lv/{domain}/{zid}/0/0/NN/%/{ns}/talker")]
    gids = {}
    for n, (topic, qos) in enumerate((("tf", "::,100:,:,:,,"), ("tf_static", ":1:,1:,:,:,,")), start=1):
        token = f"@ros2_lv/{domain}/{zid}/0/{n}/MP/%/{ns}/talker/%{within.replace('/', '%')}{topic}/{TYPE}/{HASH}/{qos}"
        tokens.append(lv.declare_token(token))
        gids[topic] = bytes(range(16 * (n - 1), 16 * n))
    static = ext.declare_advanced_publisher(
        s, key(domain, within + "tf_static"), cache=ext.CacheConfig(max_samples=1),
        sample_miss_detection=ext.MissDetectionConfig(sporadic_heartbeat=0.5), publisher_detection=True,
        reliability=zenoh.Reliability.RELIABLE)
    dynamic = s.declare_publisher(key(domain, within + "tf"), reliability=zenoh.Reliability.RELIABLE)
    seq = {"tf": 0, "tf_static": 0}

    def put(publisher, topic, transforms):
        seq[topic] += 1
        attachment = struct.pack("<qqB16s", seq[topic], time.time_ns(), 16, gids[topic])
        publisher.put(bytes(STORE.serialize_cdr(message(transforms), "tf2_msgs/msg/TFMessage")), attachment=attachment)

    for m in messages:
        if m["topic"] == "tf_static":
            put(static, "tf_static", m["transforms"])
    print("static", flush=True)
    if sys.stdin.readline().strip() == "go":
        for m in messages:
            if m["topic"] == "tf":
                put(dynamic, "tf", m["transforms"])
                time.sleep(0.002)
        print("done", flush=True)
    sys.stdin.read()
    s.close()


def listen(endpoint, domain):
    s = session(endpoint)
    out = threading.Lock()

    def printer(topic):
        def on(sample):
            attachment = sample.attachment
            line = json.dumps({"topic": topic, "key": str(sample.key_expr), "payload": sample.payload.to_bytes().hex(),
                               "attachment": None if attachment is None else attachment.to_bytes().hex()})
            with out:
                print(line, flush=True)
        return on

    print("ready", flush=True)  # (before any sample line: the history may come at once)
    subs = [s.declare_subscriber(key(domain, "tf"), printer("tf")),
            ext.declare_advanced_subscriber(
                s, key(domain, "tf_static"), printer("tf_static"),
                history=ext.HistoryConfig(detect_late_publishers=True, max_samples=100),
                recovery=ext.RecoveryConfig(heartbeat=True), subscriber_detection=True)]
    for line in sys.stdin:
        if line.strip() == "tokens":
            found = [str(r.ok.key_expr) for r in s.liveliness().get(f"@ros2_lv/{domain}/**", timeout=2.0)
                     if r.ok is not None]
            with out:
                print(json.dumps({"tokens": sorted(found)}), flush=True)
    for sub in subs:
        sub.undeclare()
    s.close()


if __name__ == "__main__":
    if sys.argv[1] == "talk":
        talk(sys.argv[2], int(sys.argv[3]), json.loads(sys.argv[4]), *sys.argv[5:6])
    else:
        listen(sys.argv[2], int(sys.argv[3]))

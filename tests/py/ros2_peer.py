#!/usr/bin/env python3
"""An independent ROS 2 peer for tests/ros2.rs, built only on implementations we did not write:
rosbags (CDR, type hashes, rosbag2 MCAP), mcap + mcap-ros2-support (MCAP with zstd chunks) and
eclipse-zenoh (the Zenoh session, zenoh-ext serialisation).

    ros2_peer.py live --connect EP [--encoding rgb8] [--want N] [--seconds S]
        Publishes camera frames exactly as rmw_zenoh_cpp (Jazzy) would: topic keys with the
        RIHS01 type hash rosbags computes, CDR payloads, the (sequence, timestamp, GID)
        attachment, node and publisher liveliness tokens. Subscribes to the daemon's
        vision_msgs/Detection3DArray on the key a Jazzy subscriber would use, deserialises each
        sample with rosbags and checks it field by field; prints a JSON summary.
    ros2_peer.py listen --connect EP [--want N] [--seconds S]
        Only the subscriber side (for bag replay).
    ros2_peer.py write-bag OUT.mcap --writer rosbags|mcap [--frames N]
        Writes a rosbag2 MCAP bag of the same frames.
    ros2_peer.py odometry [--decode HEX]
        Prints rosbags' RIHS01 hash of nav_msgs/msg/Odometry and its CDR of a fixed message
        (see odometry_message), and with --decode the fields of the given CDR as rosbags reads it.
    ros2_peer.py publish-odom --connect EP --topic T [--seconds S] [--x X] [--y Y] [--yaw RAD]
        Publishes nav_msgs/Odometry at 50 Hz exactly as rmw_zenoh_cpp (Jazzy) would, stamped
        with the current time, the base at (X, Y) turned by YAW; prints how many it sent.
    ros2_peer.py publish-tf --connect EP --base B --odom O [--seconds S] [--x X] [--y Y] [--yaw RAD]
        Publishes tf2_msgs/TFMessage on /tf as a robot's localisation and odometry would: at 50 Hz
        O -> B (the base 2 m along odom's X) with B -> B/laser, and at 10 Hz map -> O stamped
        0.3 s ahead (a transform tolerance), so that the base is at (X, Y) turned by YAW in the map.

The frames: 640x480, a wall at 3 m and a box face at 2 m over the left half, the RealSense
driver's topics and frame ids, stamps 100 ms apart.
"""
import argparse
import json
import math
import os
import sys
import threading
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from ros2_msgs import typestore  # noqa: E402

TS = typestore()
T = TS.types
RGB, DEPTH, INFO = (
    "/camera/camera/color/image_raw",
    "/camera/camera/aligned_depth_to_color/image_raw",
    "/camera/camera/color/camera_info",
)
OUT_TOPIC = "/robot_1/front/detections_3d"
LOCO = {"forklift", "pallet", "pallet_truck", "small_load_carrier", "stillage"}
W, H = 640, 480
FRAME_ID = "camera_color_optical_frame"
FX = FY = 600.0
T0 = 1_765_000_000 * 10**9


def dds(msgtype):
    pkg, kind, name = msgtype.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def key(topic, msgtype):
    return f"0/{topic.lstrip('/')}/{dds(msgtype)}/{TS.hash_rihs01(msgtype)}"


def header(stamp_ns):
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9),
        frame_id=FRAME_ID,
    )


def frame_messages(i, encoding="rgb8"):
    stamp = T0 + i * 100_000_000
    rgb = np.full((H, W, 3), 128, np.uint8)
    rgb[:, :, 0] = 40 + (i % 50)
    depth = np.full((H, W), 3000, np.uint16)
    depth[100:400, 0:320] = 2000
    Image = T["sensor_msgs/msg/Image"]
    colour = Image(header=header(stamp), height=H, width=W, encoding=encoding, is_bigendian=0,
                   step=W * 3, data=rgb.reshape(-1))
    # Aligned depth carries the colour image's stamp plus a little (the tolerance pairs them).
    d = Image(header=header(stamp + 2_000_000), height=H, width=W, encoding="16UC1",
              is_bigendian=0, step=W * 2, data=depth.view(np.uint8).reshape(-1))
    info = T["sensor_msgs/msg/CameraInfo"](
        header=header(stamp), height=H, width=W, distortion_model="plumb_bob",
        d=np.zeros(5), k=np.array([FX, 0, W / 2, 0, FY, H / 2, 0, 0, 1], dtype=np.float64),
        r=np.eye(3).reshape(-1), p=np.array([FX, 0, W / 2, 0, 0, FY, H / 2, 0, 0, 0, 1, 0],
                                            dtype=np.float64),
        binning_x=0, binning_y=0,
        roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0,
                                                  do_rectify=False))
    return stamp, [
        (RGB, "sensor_msgs/msg/Image", colour),
        (DEPTH, "sensor_msgs/msg/Image", d),
        (INFO, "sensor_msgs/msg/CameraInfo", info),
    ]


def session(connect):
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([connect]))
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def check_detections(msg, stamps, errors):
    """Field-by-field checks of one deserialised Detection3DArray."""
    stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
    if stamp not in stamps:
        errors.append(f"header stamp {stamp} is not a published colour stamp")
    if msg.header.frame_id != FRAME_ID:
        errors.append(f"frame id {msg.header.frame_id!r}")
    for d in msg.detections:
        if d.header.frame_id != FRAME_ID or d.header.stamp != msg.header.stamp:
            errors.append("a detection's header differs from the array's")
        if len(d.results) != 1:
            errors.append(f"{len(d.results)} results")
            continue
        h = d.results[0].hypothesis
        if h.class_id not in LOCO:
            errors.append(f"class {h.class_id!r}")
        if not 0.0 < h.score <= 1.0:
            errors.append(f"score {h.score}")
        c, q, s = d.bbox.center.position, d.bbox.center.orientation, d.bbox.size
        if abs(math.sqrt(q.x**2 + q.y**2 + q.z**2 + q.w**2) - 1.0) > 1e-6:
            errors.append(f"quaternion {q}")
        if not (s.x > 0 and s.y > 0 and s.z > 0):
            errors.append(f"size {s}")
        if not 1.0 < c.z < 6.0:
            errors.append(f"centre z {c.z} outside the scene's depths")
        if d.results[0].pose.pose.position != c:
            errors.append("results[0].pose is not the box centre")


class Listener:
    def __init__(self, sess, stamps):
        import zenoh.ext

        self.zext = zenoh.ext
        self.stamps = stamps
        self.samples = []
        self.errors = []
        self.lock = threading.Lock()
        self.sub = sess.declare_subscriber(key(OUT_TOPIC, "vision_msgs/msg/Detection3DArray"),
                                           self.on_sample)

    def on_sample(self, sample):
        try:
            msg = TS.deserialize_cdr(sample.payload.to_bytes(), "vision_msgs/msg/Detection3DArray")
            att = self.zext.z_deserialize(
                tuple[self.zext.Int64, self.zext.Int64, bytes], sample.attachment)
        except Exception as e:  # noqa: BLE001
            with self.lock:
                self.errors.append(f"undecodable sample: {e!r}")
            return
        with self.lock:
            check_detections(msg, self.stamps, self.errors)
            self.samples.append({
                "key": str(sample.key_expr),
                "seq": int(att[0]), "source_timestamp": int(att[1]), "gid": att[2].hex(),
                "stamp": msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec,
                "detections": [
                    {"class_id": d.results[0].hypothesis.class_id,
                     "score": d.results[0].hypothesis.score,
                     "center": [d.bbox.center.position.x, d.bbox.center.position.y,
                                d.bbox.center.position.z],
                     "size": [d.bbox.size.x, d.bbox.size.y, d.bbox.size.z], "id": d.id}
                    for d in msg.detections if d.results],
            })


def graph(sess):
    tokens = []
    for reply in sess.liveliness().get("@ros2_lv/0/**", timeout=2.0):
        if reply.ok is not None:
            tokens.append(str(reply.ok.key_expr))
    return sorted(tokens)


def wait(listener, want, seconds, tick=None):
    deadline = time.time() + seconds
    i = 0
    while time.time() < deadline:
        if tick is not None:
            tick(i)
        i += 1
        with listener.lock:
            if want and len(listener.samples) >= want:
                break
        time.sleep(0.1)


def live(args):
    import zenoh.ext

    sess = session(args.connect)
    stamps = set()
    listener = Listener(sess, stamps)
    # Liveliness tokens of a camera driver node, as rmw_zenoh would declare them.
    zid = str(sess.zid())
    tokens = [sess.liveliness().declare_token(f"@ros2_lv/0/{zid}/0/0/NN/%/%camera/camera")]
    pubs = {}
    for n, (topic, msgtype) in enumerate([(RGB, "sensor_msgs/msg/Image"),
                                          (DEPTH, "sensor_msgs/msg/Image"),
                                          (INFO, "sensor_msgs/msg/CameraInfo")]):
        tok = (f"@ros2_lv/0/{zid}/0/{n + 1}/MP/%/%camera/camera/{topic.replace('/', '%')}/"
               f"{dds(msgtype)}/{TS.hash_rihs01(msgtype)}/2::,5:,:,:,,")
        tokens.append(sess.liveliness().declare_token(tok))
        pubs[topic] = (sess.declare_publisher(key(topic, msgtype)), os.urandom(16))

    def tick(i):
        stamp, msgs = frame_messages(i, args.encoding)
        with listener.lock:
            stamps.add(stamp)
        for topic, msgtype, msg in msgs:
            pub, gid = pubs[topic]
            att = zenoh.ext.z_serialize((zenoh.ext.Int64(i + 1), zenoh.ext.Int64(time.time_ns()),
                                         gid))
            pub.put(bytes(TS.serialize_cdr(msg, msgtype)), attachment=att)

    wait(listener, args.want, args.seconds, tick)
    report(listener, graph(sess))
    for t in tokens:
        t.undeclare()
    sess.close()


def listen(args):
    sess = session(args.connect)
    stamps = {T0 + i * 100_000_000 for i in range(1000)}
    listener = Listener(sess, stamps)
    wait(listener, args.want, args.seconds)
    report(listener, graph(sess))
    sess.close()


def report(listener, tokens):
    with listener.lock:
        print(json.dumps({
            "samples": listener.samples,
            "errors": listener.errors,
            "tokens": tokens,
            "hashes": {t: TS.hash_rihs01(t) for t in (
                "sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo",
                "vision_msgs/msg/Detection3DArray")},
        }))


def write_bag(args):
    frames = [frame_messages(i) for i in range(args.frames)]
    if args.writer == "rosbags":
        from rosbags.rosbag2 import StoragePlugin, Writer

        with Writer(args.out, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            conns = {}
            for _, msgs in frames:
                for topic, msgtype, msg in msgs:
                    if topic not in conns:
                        conns[topic] = w.add_connection(topic, msgtype, typestore=TS)
            for stamp, msgs in frames:
                for topic, msgtype, msg in msgs:
                    w.write(conns[topic], stamp, TS.serialize_cdr(msg, msgtype))
    else:
        from mcap.writer import CompressionType
        from mcap_ros2.writer import Writer

        with open(args.out, "wb") as f:
            w = Writer(f, compression=CompressionType.ZSTD)
            schemas = {}
            for stamp, msgs in frames:
                for topic, msgtype, msg in msgs:
                    if msgtype not in schemas:
                        text, _ = TS.generate_msgdef(msgtype, ros_version=2)
                        schemas[msgtype] = w.register_msgdef(msgtype, text)
                    w.write_message(topic, schemas[msgtype], as_dict(msg), log_time=stamp,
                                    publish_time=stamp)
            w.finish()


def as_dict(msg):
    if hasattr(msg, "__dataclass_fields__"):
        return {k: as_dict(getattr(msg, k)) for k in msg.__dataclass_fields__ if k != "__msgtype__"}
    if isinstance(msg, np.ndarray):
        return msg.tolist() if msg.dtype != np.uint8 else bytes(msg)
    return msg


def odometry_message(stamp_ns, x=1.5, y=-2.0, yaw=0.5):
    G = "geometry_msgs/msg/"
    return T["nav_msgs/msg/Odometry"](
        header=T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9,
                                                   nanosec=stamp_ns % 10**9),
            frame_id="map"),
        child_frame_id="base_link",
        pose=T[G + "PoseWithCovariance"](
            pose=T[G + "Pose"](
                position=T[G + "Point"](x=x, y=y, z=0.0),
                orientation=T[G + "Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2),
                                                w=math.cos(yaw / 2))),
            covariance=np.arange(36, dtype=np.float64) * 0.01),
        twist=T[G + "TwistWithCovariance"](
            twist=T[G + "Twist"](linear=T[G + "Vector3"](x=0.4, y=0.0, z=0.0),
                                 angular=T[G + "Vector3"](x=0.0, y=0.0, z=0.1)),
            covariance=np.arange(36, dtype=np.float64) * -0.5))


def odometry(args):
    msgtype = "nav_msgs/msg/Odometry"
    out = {
        "hash": TS.hash_rihs01(msgtype),
        "cdr": bytes(TS.serialize_cdr(odometry_message(T0 + 123), msgtype)).hex(),
    }
    if args.decode:
        m = TS.deserialize_cdr(bytes.fromhex(args.decode), msgtype)
        out["decoded"] = as_dict(m)
    print(json.dumps(out))


def publish_at_50hz(args, node_name, topic, msgtype, depth, messages):
    """Publishes `messages(n, now_ns)` (a list of messages) every 20 ms for args.seconds as
    rmw_zenoh_cpp would: node and publisher tokens (reliable, volatile, keep last `depth`), the
    (sequence, timestamp, GID) attachment; prints how many rounds it sent."""
    import zenoh.ext

    sess = session(args.connect)
    zid = str(sess.zid())
    node = sess.liveliness().declare_token(f"@ros2_lv/0/{zid}/0/0/NN/%/%/{node_name}")
    tok = sess.liveliness().declare_token(
        f"@ros2_lv/0/{zid}/0/1/MP/%/%/{node_name}/{topic.replace('/', '%')}/"
        f"{dds(msgtype)}/{TS.hash_rihs01(msgtype)}/1:2:,{depth}:,:,:,,")
    pub = sess.declare_publisher(key(topic, msgtype))
    gid = os.urandom(16)
    n = 0
    deadline = time.time() + args.seconds
    while time.time() < deadline:
        n += 1
        now = time.time_ns()
        for msg in messages(n, now):
            att = zenoh.ext.z_serialize((zenoh.ext.Int64(n), zenoh.ext.Int64(now), gid))
            pub.put(bytes(TS.serialize_cdr(msg, msgtype)), attachment=att)
        time.sleep(0.02)
    print(json.dumps({"published": n}))
    tok.undeclare()
    node.undeclare()
    sess.close()


def publish_odom(args):
    publish_at_50hz(args, "localisation", args.topic, "nav_msgs/msg/Odometry", 10,
                    lambda n, now: [odometry_message(now, args.x, args.y, args.yaw)])


def transform(parent, child, stamp_ns, xyz, yaw):
    G = "geometry_msgs/msg/"
    return T[G + "TransformStamped"](
        header=T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9,
                                                   nanosec=stamp_ns % 10**9),
            frame_id=parent),
        child_frame_id=child,
        transform=T[G + "Transform"](
            translation=T[G + "Vector3"](x=xyz[0], y=xyz[1], z=xyz[2]),
            rotation=T[G + "Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))))


def publish_tf(args):
    msgtype = "tf2_msgs/msg/TFMessage"
    # map_from_base = map_from_odom * odom_from_base, odom_from_base = (2, 0, 0): odom sits at
    # (X, Y) - R(YAW) (2, 0, 0) in the map, turned by YAW.
    odom_xy = (args.x - 2 * math.cos(args.yaw), args.y - 2 * math.sin(args.yaw))

    def messages(n, now):
        msgs = [[transform(args.odom, args.base, now, (2.0, 0.0, 0.0), 0.0),
                 transform(args.base, args.base + "/laser", now, (0.3, 0.0, 0.2), 0.0)]]
        if n % 5 == 1:
            msgs.insert(0, [transform("map", args.odom, now + 300_000_000,
                                      (odom_xy[0], odom_xy[1], 0.0), args.yaw)])
        return [T[msgtype](transforms=t) for t in msgs]

    publish_at_50hz(args, "robot_state", "/tf", msgtype, 100, messages)


def main():
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="cmd", required=True)
    lv = sub.add_parser("live")
    lv.add_argument("--connect", required=True)
    lv.add_argument("--encoding", default="rgb8")
    lv.add_argument("--want", type=int, default=3)
    lv.add_argument("--seconds", type=float, default=30)
    ls = sub.add_parser("listen")
    ls.add_argument("--connect", required=True)
    ls.add_argument("--want", type=int, default=3)
    ls.add_argument("--seconds", type=float, default=30)
    wb = sub.add_parser("write-bag")
    wb.add_argument("out")
    wb.add_argument("--writer", choices=["rosbags", "mcap"], required=True)
    wb.add_argument("--frames", type=int, default=10)
    od = sub.add_parser("odometry")
    od.add_argument("--decode")
    po = sub.add_parser("publish-odom")
    po.add_argument("--topic", required=True)
    pt = sub.add_parser("publish-tf")
    pt.add_argument("--base", required=True)
    pt.add_argument("--odom", required=True)
    for pp in (po, pt):
        pp.add_argument("--connect", required=True)
        pp.add_argument("--seconds", type=float, default=5)
        pp.add_argument("--x", type=float, default=0.0)
        pp.add_argument("--y", type=float, default=0.0)
        pp.add_argument("--yaw", type=float, default=0.0)
    args = p.parse_args()
    {"live": live, "listen": listen, "write-bag": write_bag, "odometry": odometry,
     "publish-odom": publish_odom, "publish-tf": publish_tf}[args.cmd](args)


if __name__ == "__main__":
    main()

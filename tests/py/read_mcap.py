"""Reads an MCAP file written by `hdf3d record` with the `mcap` reader and
`mcap-protobuf-support`'s decoder (the schemas are the ones stored in the file) and prints a JSON
summary: per topic its schema, message encoding and count; every SceneUpdate's cubes and
labels; every image's format, size and JPEG start; the first calibration's K.

    python tests/py/read_mcap.py FILE.mcap
"""
import json
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def main(path):
    topics = {}
    scenes, images, calibrations, transforms = [], [], [], []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, proto in reader.iter_decoded_messages():
            t = topics.setdefault(
                channel.topic,
                {"schema": schema.name, "schema_encoding": schema.encoding,
                 "message_encoding": channel.message_encoding, "count": 0},
            )
            t["count"] += 1
            if schema.name == "foxglove.SceneUpdate":
                scenes.append({
                    "log_time": message.log_time,
                    "entities": [{
                        "id": e.id,
                        "frame_id": e.frame_id,
                        "time_ns": e.timestamp.seconds * 10**9 + e.timestamp.nanos,
                        "cubes": [{
                            "position": [c.pose.position.x, c.pose.position.y, c.pose.position.z],
                            "size": [c.size.x, c.size.y, c.size.z],
                            "color": [c.color.r, c.color.g, c.color.b, c.color.a],
                        } for c in e.cubes],
                        "texts": [x.text for x in e.texts],
                    } for e in proto.entities],
                })
            elif schema.name == "foxglove.CompressedImage":
                images.append({"format": proto.format, "bytes": len(proto.data),
                               "jpeg": proto.data[:2] == b"\xff\xd8", "frame_id": proto.frame_id})
            elif schema.name == "foxglove.CameraCalibration":
                calibrations.append({"width": proto.width, "height": proto.height, "K": list(proto.K)})
            elif schema.name == "foxglove.FrameTransform":
                transforms.append({"parent": proto.parent_frame_id, "child": proto.child_frame_id})
    print(json.dumps({"topics": topics, "scenes": scenes, "images": images,
                      "calibrations": calibrations[:1], "transforms": transforms[:1]}))


if __name__ == "__main__":
    main(sys.argv[1])

"""A client that knows only zenoh-python, msgpack and the documented wire format (README, "Wire
format") — none of the project's code. It sends a JointState, reads it back from the relay's
stream and calls the relay's RPC; prints what it saw as JSON."""
import json
import sys
import time

import msgpack
import zenoh

endpoint, namespace = sys.argv[1], sys.argv[2]
conf = zenoh.Config()
conf.insert_json5("mode", '"client"')
conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
conf.insert_json5("scouting/multicast/enabled", "false")
conf.insert_json5("namespace", json.dumps(namespace))


def array(values, dtype="<f8"):
    import struct
    return {"dtype": dtype, "shape": [len(values)], "data": struct.pack(f"<{len(values)}d", *values)}


with zenoh.open(conf) as session:
    seen = []
    sub = session.declare_subscriber("t/relay/out/JointState", zenoh.handlers.FifoChannel(16))
    pub = session.declare_publisher("t/relay/in/JointState",
                                    encoding=zenoh.Encoding("application/msgpack;cgda.JointState/1"))
    while not pub.matching_status.matching:
        time.sleep(0.01)
    body = msgpack.packb({"names": ["a", "b"], "position": array([1.5, -2.0]), "stamp": 7.0})
    header = msgpack.packb([1, 0, time.time_ns(), "plain"])
    for _ in range(20):
        pub.put(body, attachment=header)
        sample = sub.try_recv()
        deadline = time.monotonic() + 0.5
        while sample is None and time.monotonic() < deadline:
            time.sleep(0.01)
            sample = sub.try_recv()
        if sample is not None:
            break
    msg = msgpack.unpackb(sample.payload.to_bytes())
    pos = msg["position"]
    import struct
    values = list(struct.unpack(f"<{pos['shape'][0]}d", pos["data"]))
    source = msgpack.unpackb(sample.attachment.to_bytes())[3]
    request = msgpack.packb({"words": ["get", "received"]})
    replies = list(session.get("relay/rpc", payload=request,
                               encoding=zenoh.Encoding("application/msgpack;cgda.RpcRequest/1"), timeout=5))
    reply = msgpack.unpackb(replies[0].ok.payload.to_bytes())
    text = list(session.get("relay/rpc", payload="get errors", encoding=zenoh.Encoding("text/plain"), timeout=5))
    print(json.dumps({"encoding": str(sample.encoding), "names": msg["names"], "position": values,
                      "source": source, "rpc": reply, "rpc_text": msgpack.unpackb(text[0].ok.payload.to_bytes())}))

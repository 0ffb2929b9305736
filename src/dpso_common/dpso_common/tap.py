"""A node's own record of the messages it publishes and receives, as CDR bytes, for the bag of a
run (dpso_experiments/recorder.py merges taps into it). A recorder in another process costs
every message one more delivery between processes; a tap costs a serialisation and a list
append. No ROS: the node serialises, this module stores.

Format: a stream of records, little-endian. A topic record: b'T', u16 id, u32 n, then n bytes of
JSON {"topic", "type" ('pkg/msg/Name'), "qos" (offered QoS profiles, rosbag2's form)}. A message
record: b'M', u16 id, i64 log time [ns, wall clock], u32 n, n bytes of CDR. Records go to disk
in blocks through a BackgroundWriter; a torn last record (the node killed mid-write) is dropped
on reading. A restarted node appends its own topic records again (same ids, same topics).
"""
import json
import struct

from .background import BlockFile

BLOCK = 256              # records buffered before a write is handed to the writer
_TOPIC = struct.Struct('<cHI')
_MSG = struct.Struct('<cHqI')


class TapWriter:
    def __init__(self, path, writer):
        self.file = BlockFile(path, writer, BLOCK)
        self.ids = {}                    # topic -> id
        self.count = 0

    def topic(self, topic, type_name, qos):
        """Register a topic (once); returns its id for write()."""
        if topic not in self.ids:
            i = self.ids[topic] = len(self.ids)
            meta = json.dumps(dict(topic=topic, type=type_name, qos=qos)).encode()
            self.file.add(_TOPIC.pack(b'T', i, len(meta)) + meta)
        return self.ids[topic]

    def write(self, topic_id, log_ns, data):
        self.file.add(_MSG.pack(b'M', topic_id, log_ns, len(data)) + data)
        self.count += 1

    def flush(self):
        self.file.flush()


def read(path):
    """Yield ('topic', id, {"topic", "type", "qos"}) and ('message', id, log_ns, bytes) records
    of a tap file, in file order."""
    with open(path, 'rb') as f:
        buf = f.read()
    i, end = 0, len(buf)
    while i < end:
        kind = buf[i:i + 1]
        if kind == b'T' and i + _TOPIC.size <= end:
            _, tid, n = _TOPIC.unpack_from(buf, i)
            j = i + _TOPIC.size
            if j + n > end:
                return
            yield 'topic', tid, json.loads(buf[j:j + n])
            i = j + n
        elif kind == b'M' and i + _MSG.size <= end:
            _, tid, log_ns, n = _MSG.unpack_from(buf, i)
            j = i + _MSG.size
            if j + n > end:
                return
            yield 'message', tid, log_ns, buf[j:j + n]
            i = j + n
        else:
            return                       # torn or foreign: stop here

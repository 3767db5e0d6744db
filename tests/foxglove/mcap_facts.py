"""What an MCAP file holds, counted from its records with the Python `mcap`
package (an implementation independent of both our writer and Foxglove's
reader): every message is read in file order, without the summary section,
so a wrong statistics record cannot hide a wrong count.

    python mcap_facts.py FILE.mcap   ->  JSON on stdout:
    {"topics": {topic: {"schema": name, "count": n}}, "first_log_time_ns": t0, "last_log_time_ns": t1}
"""

import json
import sys

from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message, Schema


def facts(path):
    schemas, channels, topics = {}, {}, {}
    first = last = None
    with open(path, "rb") as f:
        for record in StreamReader(f, skip_magic=False).records:
            if isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                channel = channels[record.channel_id]
                entry = topics.setdefault(
                    channel.topic, {"schema": schemas.get(channel.schema_id, ""), "count": 0}
                )
                entry["count"] += 1
                first = record.log_time if first is None else min(first, record.log_time)
                last = record.log_time if last is None else max(last, record.log_time)
    return {"topics": topics, "first_log_time_ns": first, "last_log_time_ns": last}


if __name__ == "__main__":
    json.dump(facts(sys.argv[1]), sys.stdout)
    print()

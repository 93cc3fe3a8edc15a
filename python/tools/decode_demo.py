"""Decode every message of an lfd demo file with python-mcap alone, as any user could.

Usage: decode_demo.py DEMO.mcap
Prints one JSON object: the metadata, and per topic the schema, message count and a
summary of the decoded messages. Exits non-zero when a message does not decode.
"""

import json
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory


def main(path: str) -> int:
    decoders = ProtobufDecoderFactory()
    topics: dict[str, dict] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[decoders])
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        for schema, channel, message in reader.iter_messages():
            entry = topics.setdefault(channel.topic, {"schema": schema.name if schema else None, "messages": 0})
            entry["messages"] += 1
            if channel.message_encoding == "json":
                decoded = json.loads(message.data)
                entry["keys"] = sorted(decoded)
            else:
                decoder = decoders.decoder_for(channel.message_encoding, schema)
                decoded = decoder(message.data)
                entry["fields"] = sorted(f.name for f, _ in decoded.ListFields())
    print(json.dumps({"metadata": metadata, "topics": topics}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))

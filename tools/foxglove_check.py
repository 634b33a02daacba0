"""List a recording's Foxglove channels and decode one message of each.

An outside reader of lhvp's recordings: the `mcap` package and its protobuf
decoder (`mcap-protobuf-support`), which build each message type from the
schema in the file alone; the `foxglove.*` types are also checked against
`foxglove-schemas-protobuf`'s own classes. Exit 1 when a channel has no
schema, a message does not decode, or a topic asked for is missing.

    python tools/foxglove_check.py RUN/recording.mcap [--require TOPIC ...]
"""

import argparse
import collections
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mcap")
    ap.add_argument("--require", nargs="*", default=[])
    a = ap.parse_args()
    with open(a.mcap, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        stats = summary.statistics
        import os
        stored = sum(c.compressed_size for c in summary.chunk_indexes)
        raw = sum(c.uncompressed_size for c in summary.chunk_indexes)
        print(f"{a.mcap}: {os.path.getsize(a.mcap)} bytes, {stats.message_count} messages, "
              f"{len(summary.channels)} channels, {len(summary.schemas)} schemas; "
              f"{len(summary.chunk_indexes)} chunks, compression "
              f"{sorted({c.compression for c in summary.chunk_indexes})}: "
              f"{raw} bytes of records stored in {stored}")
        counts = collections.Counter()
        for cid, n in stats.channel_message_counts.items():
            counts[summary.channels[cid].topic] = n
        decoded = {}
        bad = []
        factory = DecoderFactory()
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding != "protobuf" or channel.topic in decoded:
                continue
            if schema is None:
                bad.append(f"{channel.topic}: no schema")
                continue
            decode = factory.decoder_for(channel.message_encoding, schema)
            decoded[channel.topic] = (schema.name, decode(message.data), message.log_time)
    print(f"{'topic':28} {'schema':28} {'messages':>9}")
    for cid in sorted(summary.channels):
        ch = summary.channels[cid]
        sc = summary.schemas.get(ch.schema_id)
        print(f"{ch.topic:28} {(sc.name if sc else '(none: ' + ch.message_encoding + ')'):28} "
              f"{counts[ch.topic]:>9}")
    for topic, (schema, proto, log_time) in sorted(decoded.items()):
        if schema.startswith("foxglove."):
            # The same bytes through the published Foxglove classes.
            import importlib
            mod = importlib.import_module("foxglove_schemas_protobuf." + schema.split(".")[1] + "_pb2")
            cls = getattr(mod, schema.split(".")[1])
            cls.FromString(proto.SerializeToString())
        text = " ".join(str(proto).split())
        print(f"  {topic} @ {log_time / 1e9:.3f}: {text[:150]}{'…' if len(text) > 150 else ''}")
    for t in a.require:
        if t not in decoded:
            bad.append(f"{t}: no message decoded")
    for b in bad:
        print("FAIL", b, file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

"""
What takes the space in a bag: per topic, message count, raw CDR bytes, compressed bytes; per file, its parts.

    .venv/bin/python bench/bag_size.py bags/replay/jonswap_beam [--level 3]

Per topic: the messages, their CDR bytes, and those bytes compressed alone (zstd at
``--level``, in 1 MiB pieces as the writer's chunks) with the 16 bytes of MessageIndex
entry each message costs outside the chunks; then per file the compressed chunks, the
MessageIndex records and the rest (header, schemas, summary), from the file's own
records.  Read with the ``mcap`` library, not the package's reader.
"""

from __future__ import annotations

import argparse
import collections
from pathlib import Path

import zstandard
from mcap.reader import make_reader

PIECE = 1 << 20
INDEX_ENTRY = 16          # MessageIndex: (log_time u64, offset u64) per message


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip(), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("bag", help="a bag directory or an .mcap file")
    parser.add_argument("--level", type=int, default=3, help="zstd level of the per-topic estimate")
    args = parser.parse_args()
    path = Path(args.bag)
    files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    compress = zstandard.ZstdCompressor(level=args.level).compress
    by_topic: dict[str, list[bytes]] = collections.defaultdict(list)
    total_file = total_chunks = total_index = 0
    for f in files:
        with open(f, "rb") as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            for _, channel, message in reader.iter_messages(log_time_order=False):
                by_topic[channel.topic].append(bytes(message.data))
        size = f.stat().st_size
        chunks = sum(c.compressed_size for c in summary.chunk_indexes)
        index = sum(c.message_index_length for c in summary.chunk_indexes)
        total_file, total_chunks, total_index = total_file + size, total_chunks + chunks, total_index + index
        print(f"{f.name}: {size / 1e6:.3f} MB = compressed chunks {chunks / 1e6:.3f} MB "
              f"({len(summary.chunk_indexes)} chunks, "
              f"{sum(c.uncompressed_size for c in summary.chunk_indexes) / 1e6:.2f}"
              f" MB uncompressed) + message indexes {index / 1e6:.3f} MB + the rest "
              f"{(size - chunks - index) / 1e6:.3f} MB")
    rows = []
    for topic, msgs in by_topic.items():
        raw = b"".join(msgs)
        packed = sum(len(compress(raw[i:i + PIECE])) for i in range(0, len(raw), PIECE))
        rows.append((topic, len(msgs), len(raw), packed, INDEX_ENTRY * len(msgs)))
    rows.sort(key=lambda r: -(r[3] + r[4]))
    whole = sum(r[3] + r[4] for r in rows) or 1
    print(f"\n{'topic':26s} {'messages':>9s} {'CDR bytes':>11s} {'per msg':>8s} {'zstd alone':>11s} "
          f"{'+ index':>9s} {'share':>6s}")
    for topic, n, raw, packed, index in rows:
        print(f"{topic:26s} {n:9d} {raw:11d} {raw / n:8.0f} {packed:11d} {index:9d} "
              f"{100 * (packed + index) / whole:5.1f}%")
    print(f"{'total':26s} {sum(r[1] for r in rows):9d} {sum(r[2] for r in rows):11d} {'':8s} "
          f"{sum(r[3] for r in rows):11d} {sum(r[4] for r in rows):9d}")
    print(f"\nbag: {total_file / 1e6:.3f} MB in {len(files)} file(s); chunks {total_chunks / 1e6:.3f} MB, "
          f"message indexes {total_index / 1e6:.3f} MB")


if __name__ == "__main__":
    import sys

    from results import command_line, record_results, tee_stdout

    with tee_stdout() as printed:
        main()
    bag = next((a for a in sys.argv[1:] if not a.startswith("-")), "")
    record_results(f"Bag size: {Path(bag).as_posix()}", printed.getvalue(), command_line())

"""Codecs for dataset format v1: compression ratio and write / read speed of the scans, one thread.

    python benchmarks/codec.py [--sequences 256] [--repeats 5] [--open-space-every 5] [--seed 0]

Encodes ``--sequences`` sequences of ``lfhcp_data.testing.synthetic_dataset.synthetic_arrays`` (1-7
critical and 0-20 random moving circles a sample, every ``--open-space-every``-th window without
obstacles) the way ``dataset.writer`` stores an array: a zarr v3 array in memory with chunks of
``DEFAULT_ROWS_PER_CHUNK`` sequences (2.2 MB of scans) inside one shard of all the sequences,
``write_empty_chunks`` on. Each codec writes the whole array and reads it back; blosc, zarr and
numpy run on one thread. Printed per codec: compression ratio (raw bytes / stored bytes), write and
read MB/s of raw data (medians of ``--repeats``, after one untimed run), and write / read time relative to the chosen codec,
``writer.compressors()`` (the baseline, marked: blosc plus the per-chunk CRC-32C). The obstacle positions (float32) are measured with
plain zstd 3 and the chosen codec. Also prints the share of scan beams at max range.
"""

from __future__ import annotations

import os

# One thread everywhere, before numpy and blosc load: the figures are per core.
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "BLOSC_NTHREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numcodecs.blosc  # noqa: E402
import numpy as np  # noqa: E402
import zarr  # noqa: E402
from zarr.codecs import BloscCodec, BloscShuffle, ZstdCodec  # noqa: E402
from zarr.storage import MemoryStore  # noqa: E402

from lfhcp_data.dataset.format import DEFAULT_ROWS_PER_CHUNK, MAX_RANGE_MM  # noqa: E402
from lfhcp_data.dataset.writer import WRITE_CONFIG, compressors  # noqa: E402
from lfhcp_data.testing.synthetic_dataset import SyntheticSpec, synthetic_arrays  # noqa: E402

MB = 1e6


def codecs() -> list[tuple[str, object]]:
    """The candidates, (label, zarr bytes-to-bytes codec); the last is the writer's choice."""
    return [
        ("zstd level 1", ZstdCodec(level=1)),
        ("zstd level 3", ZstdCodec(level=3)),
        ("blosc-zstd 1 + bitshuffle", BloscCodec(cname="zstd", clevel=1, shuffle=BloscShuffle.bitshuffle)),
        ("blosc-zstd 3 + bitshuffle", BloscCodec(cname="zstd", clevel=3, shuffle=BloscShuffle.bitshuffle)),
        (
            "blosc-zstd 3 + byte shuffle",
            compressors()[0],
        ),  # the choice without its checksum: what crc32c costs
        ("blosc-zstd 3 + byte shuffle + crc32c", compressors()),
    ]


def measure(data: np.ndarray, codec: object, repeats: int) -> tuple[float, float, float]:
    """(ratio, write s, read s) of ``data`` stored with ``codec``; times are medians of ``repeats``."""
    chunks = (DEFAULT_ROWS_PER_CHUNK, *data.shape[1:])
    writes, reads, stored = [], [], 0
    for _attempt in range(repeats + 1):  # the first run warms up and is not timed
        store: dict = {}
        array = zarr.create_array(
            store=MemoryStore(store),
            shape=data.shape,
            dtype=data.dtype,
            chunks=chunks,
            shards=data.shape,
            compressors=codec,
            fill_value=0,
            zarr_format=3,
        ).with_config(WRITE_CONFIG)
        start = time.perf_counter()
        array[:] = data
        writes.append(time.perf_counter() - start)
        start = time.perf_counter()
        back = array[:]
        reads.append(time.perf_counter() - start)
        if not np.array_equal(back, data, equal_nan=True):
            raise AssertionError("the codec did not round-trip the data")
        stored = sum(len(value.to_bytes()) for key, value in store.items() if not key.endswith("zarr.json"))
    return data.nbytes / stored, statistics.median(writes[1:]), statistics.median(reads[1:])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--sequences", type=int, default=256, help="sequences encoded (default 256)")
    parser.add_argument("--repeats", type=int, default=5, help="timed writes and reads per codec (default 5)")
    parser.add_argument(
        "--open-space-every", type=int, default=5, help="every n-th window has no obstacles (default 5)"
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.sequences < DEFAULT_ROWS_PER_CHUNK or args.sequences % DEFAULT_ROWS_PER_CHUNK:
        parser.error(f"--sequences must be a positive multiple of {DEFAULT_ROWS_PER_CHUNK} (whole chunks)")

    numcodecs.blosc.use_threads = False
    numcodecs.blosc.set_nthreads(1)
    zarr.config.set({"threading.max_workers": 1, "async.concurrency": 1})

    spec = SyntheticSpec(
        windows=-(-args.sequences // 4),
        samples_per_window=4,
        open_space_every=args.open_space_every,
        seed=args.seed,
    )
    arrays = synthetic_arrays(spec, 0, args.sequences)
    scans, obstacles = arrays["scans"], arrays["obstacles"]
    print(
        f"{args.sequences} synthetic sequences (1 window in {args.open_space_every} open space), "
        f"{(scans == MAX_RANGE_MM).mean() * 100:.0f} % of beams at max range; scans {scans.nbytes / MB:.1f} MB "
        f"raw in chunks of {DEFAULT_ROWS_PER_CHUNK} sequences ({scans[:DEFAULT_ROWS_PER_CHUNK].nbytes / MB:.1f} MB); "
        f"one thread, medians of {args.repeats}"
    )

    results = [(label, *measure(scans, codec, args.repeats)) for label, codec in codecs()]
    *_, (_, _, base_write, base_read) = results
    print(
        f"{'scans (uint16)':<38} {'ratio':>6} {'write MB/s':>11} {'read MB/s':>10} {'write time':>11} {'read time':>10}"
    )
    for i, (label, ratio, write, read) in enumerate(results):
        mark = "   <- chosen (writer.compressor), baseline" if i == len(results) - 1 else ""
        print(
            f"{label:<38} {ratio:6.2f} {scans.nbytes / MB / write:11.0f} {scans.nbytes / MB / read:10.0f} "
            f"{write / base_write:10.2f}x {read / base_read:9.2f}x{mark}"
        )

    parts = []
    for label, codec in (
        ("zstd 3", ZstdCodec(level=3)),
        ("blosc-zstd 3 + byte shuffle + crc32c (chosen)", compressors()),
    ):
        ratio, _, _ = measure(obstacles, codec, 1)
        parts.append(f"{label} {ratio:.2f}")
    print(
        f"obstacles (float32, {np.isnan(obstacles[..., 0]).mean() * 100:.0f} % empty slots NaN) ratio: "
        + ", ".join(parts)
    )


if __name__ == "__main__":
    main()

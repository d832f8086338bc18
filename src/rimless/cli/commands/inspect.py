"""``rimless inspect FILE``: the tree of any HDF5 file, and a proposed mapping."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["HELP", "NAME", "add_arguments", "run"]

NAME = "inspect"
HELP = "print the structure of a recording file (HDF5 tree, CSV columns, rosbag2 topics)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``rimless inspect``."""
    parser.add_argument("file", type=Path, help="an HDF5 file, CSV file or rosbag2 bag")
    parser.add_argument(
        "--propose-mapping",
        type=Path,
        metavar="MAP.toml",
        help="write a mapping guessed from the dataset names (HDF5 only) to this TOML file",
    )
    parser.add_argument("--force", action="store_true", help="overwrite the mapping file")


def run(args: argparse.Namespace) -> int:
    """Print the structure; with --propose-mapping write the guessed mapping."""
    from rimless.errors import RimlessError
    from rimless.io import atomic_write, detect_format
    from rimless.io.inspect import describe_hdf5, format_tree, propose_mapping

    path: Path = args.file
    if not path.exists():
        raise RimlessError(f"{path}: does not exist")
    fmt = detect_format(path)
    if fmt == "hdf5":
        import tomli_w

        print(format_tree(describe_hdf5(path)))
        mapping, notes = propose_mapping(path)
        header = [
            f"rimless mapping proposed by `rimless inspect` for {path.name}.",
            "Check every entry: units, motor ids (odd ids on the left on SCOUT), signs.",
            *notes,
        ]
        text = "".join(f"# {line}\n" for line in header) + tomli_w.dumps(mapping)
        if mapping.get("motors") and not _is_canonical(mapping):
            print()
            print("proposed mapping (check it; --propose-mapping MAP.toml writes it):")
            print(text)
        if args.propose_mapping is not None:
            with atomic_write(args.propose_mapping, force=args.force) as tmp:
                tmp.write_text(text, encoding="utf-8")
            print(f"wrote {args.propose_mapping}")
        return 0
    if args.propose_mapping is not None:
        raise RimlessError(f"{path}: --propose-mapping works on HDF5 files only")
    if fmt == "csv":
        from rimless.io import read_recording

        rec = read_recording(path)
        print(f"{path}: CSV, {len(rec)} samples, {rec.duration_s:.3f} s, ~{rec.sample_rate_hz} Hz")
        print(f"motors: {', '.join(rec.motor_ids)}")
        return 0
    from rimless.io.rosbag import rosbag_topics

    print(f"{path}: rosbag2")
    for topic, msgtype, count in rosbag_topics(path):
        print(f"  {topic}  {msgtype}  {count} messages")
    return 0


def _is_canonical(mapping: dict[str, object]) -> bool:
    time = mapping.get("time")
    return isinstance(time, dict) and time.get("dataset") == "/time" and "field" not in time

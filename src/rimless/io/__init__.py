"""Recording files: canonical HDF5, any HDF5 layout through a mapping, CSV and rosbag2.

See ``docs/recording-format.md`` for the canonical layout, the mapping files, the CSV columns
and the rosbag2 topics. h5py is a core dependency; rosbags (the ``ros`` extra) is imported
only when a bag is read or written.
"""

from __future__ import annotations

from rimless.io._common import Contacts
from rimless.io.api import (
    FORMATS,
    Format,
    detect_format,
    iter_chunks,
    read_contacts,
    read_recording,
    write_contacts,
    write_recording,
)
from rimless.io.atomic import atomic_write
from rimless.io.inspect import H5Node, describe_hdf5, propose_mapping
from rimless.io.layout import SCOUT_MOTOR_IDS, SCOUT_MOTOR_POSITIONS
from rimless.io.mapping import (
    RecordingMapping,
    RosbagSpec,
    SignalSpec,
    TimeSpec,
    load_mapping,
    mapping_from_dict,
    mapping_to_toml,
)
from rimless.io.regularize import (
    TimingReport,
    long_gap_note,
    regularize,
    slice_recording,
    timing_report,
)

__all__ = [
    "FORMATS",
    "SCOUT_MOTOR_IDS",
    "SCOUT_MOTOR_POSITIONS",
    "Contacts",
    "Format",
    "H5Node",
    "RecordingMapping",
    "RosbagSpec",
    "SignalSpec",
    "TimeSpec",
    "TimingReport",
    "atomic_write",
    "describe_hdf5",
    "detect_format",
    "iter_chunks",
    "load_mapping",
    "long_gap_note",
    "mapping_from_dict",
    "mapping_to_toml",
    "propose_mapping",
    "read_contacts",
    "read_recording",
    "regularize",
    "slice_recording",
    "timing_report",
    "write_contacts",
    "write_recording",
]

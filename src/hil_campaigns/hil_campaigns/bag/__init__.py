"""rosbag2 writing and reading for campaign runs: bulk CDR with numpy, a fast MCAP storage.

One module per concern, as rosbags lays out its ``rosbag2`` package:

* :mod:`~hil_campaigns.bag.cdr`: bulk CDR. A :class:`CdrLayout` describes a fixed-layout message
  type as a numpy structured dtype over a template's bytes; N messages encode with one tile plus one
  column assignment per field, decode with ``np.frombuffer``; :func:`canonical_cdr` zeroes the
  padding Fast CDR leaves uninitialised; :func:`blank` and :func:`stamp_fields` build templates
  and stamps.
* :mod:`~hil_campaigns.bag.storage_mcap`: the MCAP file, written from the specification
  (:class:`McapStorage`: chunks cut by time window, records laid out with numpy) and read back
  through its chunk indexes.
* :mod:`~hil_campaigns.bag.writer`: :class:`BagWriter` (MCAP by default, sqlite3 through rosbags),
  ``metadata.yaml`` in rosbag2 bag format 9.
* :mod:`~hil_campaigns.bag.reader`: :func:`read_bag` into :class:`BagData` / :class:`TopicData`.
* :mod:`~hil_campaigns.bag.metadata`: the metadata YAML (:func:`~hil_campaigns.bag.metadata.read_metadata`,
  the bag's one MCAP file); the run metadata (campaign text, seed, run parameters) is rosbag2
  ``custom_data`` (:func:`bag_custom_data`), no sidecar file.
* :mod:`~hil_campaigns.bag.check`: ``check_bag``, what ``hil bag check`` reports.
* :mod:`~hil_campaigns.bag.qos`: the recorded QoS profiles; :mod:`~hil_campaigns.bag.types`: the
  typestore (Jazzy + hil_msgs).

This module only re-exports the public names.
"""

from __future__ import annotations

from hil_campaigns.bag.cdr import (
    CdrLayout,
    blank,
    canonical_cdr,
    header_msg,
    layout_of,
    stamp_fields,
    stamp_msg,
)
from hil_campaigns.bag.metadata import bag_custom_data
from hil_campaigns.bag.qos import QOS_LATCHED, QOS_RELIABLE, QOS_SENSOR
from hil_campaigns.bag.reader import BagData, TopicData, read_bag
from hil_campaigns.bag.storage_mcap import McapStorage
from hil_campaigns.bag.writer import STORAGES, BagWriter

__all__ = [
    "QOS_LATCHED",
    "QOS_RELIABLE",
    "QOS_SENSOR",
    "STORAGES",
    "BagData",
    "BagWriter",
    "CdrLayout",
    "McapStorage",
    "TopicData",
    "bag_custom_data",
    "blank",
    "header_msg",
    "canonical_cdr",
    "layout_of",
    "read_bag",
    "stamp_fields",
    "stamp_msg",
]

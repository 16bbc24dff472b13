"""rosbag2-compatible MCAP bag I/O, pure Python: no rclpy needed to write or read raw CDR.

- :mod:`~liftsim_ros.io.writer`: :class:`BagWriter` writes ``<name>/<name>_N.mcap`` and
  ``metadata.yaml``.
- :mod:`~liftsim_ros.io.reader`: :class:`BagReader` reads ours and third-party rosbag2 MCAP bags.
- :mod:`~liftsim_ros.io.cdr`: rclpy message objects to and from CDR (imports rclpy).
- :mod:`~liftsim_ros.io.schemas`, :mod:`~liftsim_ros.io.qos`, :mod:`~liftsim_ros.io.metadata`:
  what rosbag2 stores about each topic and the bag.
- message codecs, one module per topic family (plain values <-> ROS messages, no rclpy
  executor): :mod:`~liftsim_ros.io.ros_time`, :mod:`~liftsim_ros.io.named_vector`,
  :mod:`~liftsim_ros.io.sway_msgs`, :mod:`~liftsim_ros.io.imu_msgs`, :mod:`~liftsim_ros.io.drive_msgs`,
  :mod:`~liftsim_ros.io.twin_msgs`, :mod:`~liftsim_ros.io.risk_msgs`, :mod:`~liftsim_ros.io.diagnostics_msgs`;
  :mod:`~liftsim_ros.io.messages` gathers them in one namespace.

Importing the package sets ``AMENT_PREFIX_PATH`` if unset (the ROS message wheels need it).
"""

import os
import sys

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from liftsim_ros.io.mcap_file import BagRecoveryWarning
from liftsim_ros.io.metadata import BagMetadata, FileInformation, TopicMetadata
from liftsim_ros.io.qos import QosProfile
from liftsim_ros.io.reader import BagMessage, BagReader, TopicInfo
from liftsim_ros.io.schemas import MessageDefinition, message_definition, type_description_hash
from liftsim_ros.io.writer import BagWriter, WriterOptions

__all__ = [
    "BagMessage",
    "BagMetadata",
    "BagReader",
    "BagRecoveryWarning",
    "BagWriter",
    "FileInformation",
    "MessageDefinition",
    "QosProfile",
    "TopicInfo",
    "TopicMetadata",
    "WriterOptions",
    "message_definition",
    "type_description_hash",
]

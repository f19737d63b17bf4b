"""hil_common: the floor every other hil-fault-lab package stands on.

- ``errors``: ``HilError``, the base of every package's error type (a ``ValueError`` with the field).
- ``config``: the one typed YAML reader (YAML 1.2 scalars, file:line of every value, size and alias
  budgets, ``base:`` inheritance) and the workspace's ``config/`` directory.
- ``rosenv``: the loopback-only DDS default (config/dds/fastdds_loopback.xml under Fast DDS), ``spin`` with rclpy's shutdown race closed, and
  ``run_node``, the one ``main()`` of every node.
- ``qos``: the QoS profiles of the project's topics, by role.
- ``stamps``: sim time in ns <-> ``builtin_interfaces/Time``.
- ``frames``: ENU/NED and FLU/FRD conversions and quaternion helpers (numpy, no numba).

``errors``, ``config`` and ``frames`` are pure Python (no rclpy); ``rosenv``, ``qos`` and ``stamps``
import the ROS client libraries.
"""

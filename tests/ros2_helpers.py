"""What the ROS 2 tests share: rmw_zenoh's router configuration (the ``router`` fixture in
conftest.py starts one) and the TFMessage key's type and hash (from rmw_zenoh's contract, not
from frametree's code)."""

from __future__ import annotations

from pathlib import Path

ROUTER_CONFIG = Path(__file__).parent / "data" / "rmw_zenoh" / "DEFAULT_RMW_ZENOH_ROUTER_CONFIG.json5"
TF_TYPE = "tf2_msgs::msg::dds_::TFMessage_"
TF_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"

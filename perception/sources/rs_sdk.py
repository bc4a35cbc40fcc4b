"""Loading pyrealsense2 (the Intel RealSense SDK's Python wrapper).

pyrealsense2 imports only where `libusb-1.0.so.0` can be found. Many machines
(containers, CI) have none; the `libusb-package` wheel carries one, so it is loaded
into the process first (`RTLD_GLOBAL`) and the SDK then finds it.
"""

from __future__ import annotations

import ctypes
from functools import cache

from perception.errors import PerceptionError


@cache
def realsense():
    """The `pyrealsense2` module, with libusb loaded first where the system has none."""
    try:
        import libusb_package

        path = libusb_package.get_library_path()
        if path is not None:
            ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)
    except (ImportError, OSError):
        pass  # the system's own libusb may still be there
    try:
        import pyrealsense2 as rs
    except ImportError as exc:
        raise PerceptionError(f"the RealSense SDK (pyrealsense2) cannot be loaded: {exc}; "
                              "install it with `pip install pyrealsense2 libusb-package`") from exc
    return rs

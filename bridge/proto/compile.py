"""`python -m bridge.proto.compile`: gesturearm.proto -> gesturearm.pb (a FileDescriptorSet).

The bridge loads the descriptor set as data (no generated code), so protoc is needed only
when the .proto changes: grpcio-tools (the test extra) carries one.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).parent
PROTO = HERE / "gesturearm.proto"
DESCRIPTORS = HERE / "gesturearm.pb"


def compile_descriptors(proto: Path = PROTO) -> bytes:
    """The FileDescriptorSet protoc makes of `proto` (raises RuntimeError with protoc's words)."""
    from grpc_tools import protoc

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "set.pb"
        rc = protoc.main(["protoc", f"-I{proto.parent}", f"--descriptor_set_out={out}", str(proto)])
        if rc != 0:
            raise RuntimeError(f"protoc failed on {proto} (exit {rc})")
        return out.read_bytes()


def main() -> int:
    """Write gesturearm.pb beside the .proto."""
    DESCRIPTORS.write_bytes(compile_descriptors())
    print(f"wrote {DESCRIPTORS}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

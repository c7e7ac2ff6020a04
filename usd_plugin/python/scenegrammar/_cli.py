"""The `scenegrammar` command of an installed wheel: the engine's own CLI binary, which the
wheel carries in `scenegrammar/_bin/` (`scripts/build-wheel`), run with this interpreter as
its usd-core bridge (`$SCENEGRAMMAR_PYTHON`, unless already set), so that an install needs
no checkout and no other Python on the path."""

from __future__ import annotations

import os
import sys
from pathlib import Path

BINARY = Path(__file__).resolve().parent / "_bin" / "scenegrammar"
"""Where a wheel puts the engine binary; absent in a checkout's package."""


def binary() -> Path | None:
    """The packaged engine binary, if this install carries one."""
    return BINARY if BINARY.is_file() else None


def main() -> None:
    exe = binary()
    if exe is None:
        sys.exit(f"error: {BINARY}: this scenegrammar package carries no engine binary; in a checkout, run "
                 "target/release/scenegrammar, or install the wheel that scripts/build-wheel builds")
    env = dict(os.environ)
    env.setdefault("SCENEGRAMMAR_PYTHON", sys.executable)
    os.execve(exe, [str(exe), *sys.argv[1:]], env)


if __name__ == "__main__":
    main()

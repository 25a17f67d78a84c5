"""Entry point of a local sweep worker process: ``python -m optgait.sweep.worker FD``."""

from __future__ import annotations

import sys

from optgait.sweep.run import worker_main

if __name__ == "__main__":
    worker_main(int(sys.argv[1]))

"""``python -m airr.fit``: the same as ``airr-fit``."""
from __future__ import annotations

import sys

from airr.fit.app import main

if __name__ == "__main__":
    sys.exit(main())

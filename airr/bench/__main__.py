"""``python -m airr.bench``: the ``airr-bench`` app (:mod:`airr.bench.app`)."""
from airr.bench.app import main

if __name__ == "__main__":
    main()

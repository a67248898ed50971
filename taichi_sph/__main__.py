"""`python -m taichi_sph`: the same as the `taichi-sph` command."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())

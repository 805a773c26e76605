"""``python -m tracker.depth [--sweep]``: time the stereo depth stage (see tracker.depth.bench)."""

import sys

from .bench import main

sys.exit(main())

"""``python -m c2c.cli``: the same command as ``c2c``."""
import sys

from c2c.cli import main

sys.exit(main())

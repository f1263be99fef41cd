"""``python -m hydrobiped.cli``: the command line."""
import sys

from hydrobiped.cli import main

sys.exit(main())

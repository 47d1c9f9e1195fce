"""Entry point: python -m continuum solve ..."""

import sys

from .cli import main

sys.exit(main())

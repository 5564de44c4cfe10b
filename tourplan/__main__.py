"""`python -m tourplan` is the same as `tourplan`."""

import sys

from .cli import main

sys.exit(main())

"""`python -m dynamac_twin`."""

import sys

from .cli import main

sys.exit(main())

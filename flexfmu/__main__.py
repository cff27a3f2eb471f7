"""`python -m flexfmu ...`: the same command line as the `flexfmu` console script."""

import sys

from .cli import main

sys.exit(main())

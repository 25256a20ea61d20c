"""`python -m mehpp_cad` runs the `mehpp` command line."""

import sys

from .cli import main

sys.exit(main())

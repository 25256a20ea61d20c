"""`python -m mehpp_cad` runs the `mehpp` command line."""

from .cli import entry

entry()

"""`python -m scenarios.cli`: the `gesturearm` command."""

import sys

from scenarios.cli.main import main

sys.exit(main())

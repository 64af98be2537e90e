"""`python -m spacetime.cli ...`: the `spacetime` command."""

import sys

from spacetime.cli.commands import main

sys.exit(main())

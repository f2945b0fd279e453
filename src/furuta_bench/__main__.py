"""``python -m furuta_bench ...`` is the ``furuta-bench`` command (the same ``main``, the same exit codes)."""

import sys

from furuta_bench.commands.cli import main

sys.exit(main())

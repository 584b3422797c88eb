import sys

from mmbench.bench.cli.console import main

sys.exit(main())

import sys

from mmbench.bench.cli import main

sys.exit(main())

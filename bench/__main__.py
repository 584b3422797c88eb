import sys

from mmbench.bench.console import main

sys.exit(main())

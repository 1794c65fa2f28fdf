import sys

from mavlink.cli import main

sys.exit(main())

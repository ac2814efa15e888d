import sys

from sphdem.cli import main

sys.exit(main())

import sys

from vsprite.precompute.cli import main

sys.exit(main())

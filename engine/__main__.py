import sys

from vsprite.cli import main

sys.exit(main())

import sys

from vinenav.cli.main import main

sys.exit(main())

import sys

from reproduce.studies.escape.command import main

sys.exit(main())

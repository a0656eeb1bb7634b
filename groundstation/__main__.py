"""`python -m groundstation` is `beavis-gs` (the tests and the benchmarks start it so, with the
interpreter they run in)."""

from groundstation.programs.cli import main

raise SystemExit(main())

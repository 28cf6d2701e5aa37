from smolagg.sweep.cli import main

raise SystemExit(main())

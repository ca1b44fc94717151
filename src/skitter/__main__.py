from skitter.cli import main

raise SystemExit(main())

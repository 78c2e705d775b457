"""``python -m petrictl`` runs the command line."""

from petrictl.cli.main import main

if __name__ == "__main__":  # pragma: no cover - exercised by the CLI tests via subprocess
    main()

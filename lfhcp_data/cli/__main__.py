"""``python -m lfhcp_data.cli`` runs the command line (used by tests that kill a real process)."""

from . import main

main()

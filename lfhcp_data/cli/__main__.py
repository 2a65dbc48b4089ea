"""``python -m lfhcp_data.cli`` runs the command line (used by tests that kill a real process)."""

from lfhcp_data.cli import main

main()

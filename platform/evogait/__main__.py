"""``python -m evogait`` runs the command line."""

from evogait.cli.app import main

main()

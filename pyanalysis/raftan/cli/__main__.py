"""python -m raftan.cli: the raftan command."""

from . import main

main()

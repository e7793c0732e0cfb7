"""``python -m frozenlab``: the same as the ``frozenlab`` command."""

from frozenlab.cli import main

if __name__ == "__main__":
    main()

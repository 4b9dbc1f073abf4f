"""``python -m mcvesicle``: the same command line as the ``mcvesicle`` script."""

from .cli import main

if __name__ == "__main__":
    main()

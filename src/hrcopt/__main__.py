"""``python -m hrcopt``: the ``hrcopt`` command (:func:`hrcopt.cli.main.main`)."""

from hrcopt.cli.main import main

if __name__ == "__main__":
    main()

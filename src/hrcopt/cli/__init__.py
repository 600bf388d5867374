"""The ``hrcopt`` command line: a thin shell over the library."""

"""The ``maskgen`` command line: a click group on top of the library."""

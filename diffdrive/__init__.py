"""The application on top: the ``diffdrive`` console script (CLI), the benchmark and progress output."""

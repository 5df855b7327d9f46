"""What every other folder of ``affenv`` uses: argument validation (one message format),
the compiled code's cache (numba), parallel runs (local processes or Ray), the paired
statistics and the reports' provenance. Imports nothing else of ``affenv``."""

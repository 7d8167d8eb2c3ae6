"""Task-level planning: ASP (clingo) programs and the symbol-to-geometry table."""

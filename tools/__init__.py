"""Developer tools: the golden tiny studies and the mutation check (not shipped in the wheel)."""

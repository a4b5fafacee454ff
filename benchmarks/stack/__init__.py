"""The live operation stack's frames against its bake's (issue 23): ``python -m benchmarks.stack``."""

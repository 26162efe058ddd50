"""GemBench protocol runner, results files, tables and plots."""

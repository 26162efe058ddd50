"""Task registry, the GemBench variations, scene sampling, success checks and scripted experts."""

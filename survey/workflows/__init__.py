"""Workflows: engine surveys run in order towards one answer (a relief design
judged and refined in the time domain, a suite of specs). The analysis below them
only reads stores; the command line above them only calls them."""

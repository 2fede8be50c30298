"""Reports and output files: atomic writing, tables, plots, the HTML report."""

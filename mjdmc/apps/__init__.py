"""The applications built on the library: the command line, output files, Rerun recordings, figures,
the thesis' reproduction report and the benchmark harness."""

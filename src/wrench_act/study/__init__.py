"""The paper's study on the twin: its cells' result files, statistics, verdicts, figures and report."""

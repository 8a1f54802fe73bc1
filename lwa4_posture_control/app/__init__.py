"""The ``lwa4`` command and its subcommands (experiment, demo, live view): front ends over the
core, the nodes and the analysis. Nothing below imports from here."""

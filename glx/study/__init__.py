"""The study: the runs behind glx's results, their statistics and the docs made from them.

``python -m glx.study run`` runs every method × seeds on the paper's three systems
(resumable), ``python -m glx.study docs`` writes ``results/comparison.md`` and the results
of ``docs/results.md``; ``compare`` and ``models`` pair two sets of runs of the same seeds.
The statistics (``glx.study.stats``): error ÷ random, paired Wilcoxon tests, Holm's
correction. The study reads run dirs only (``glx.outputs``, ``glx.report``).
"""

"""Drawing functions of the thesis's figures, one module per chapter (``ch4`` .. ``ch7``):
arrays and tables in, a :class:`matplotlib.figure.Figure` (or an image) out. The
file-to-file entry points that read the workflow's outputs live in
:mod:`fourdface.stages` (``figures_chN``)."""

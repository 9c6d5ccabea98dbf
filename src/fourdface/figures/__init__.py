"""The thesis's figures drawn from the workflow's outputs, one module per chapter
(``ch3``, ``ch4``, ...) and the contact sheet of them all (``sheet``).

Drawing functions take arrays and tables and return a :class:`matplotlib.figure.Figure`
(or an image); the file-to-file entry points of the figure rules live in
:mod:`fourdface.stages`, which save them (:func:`fourdface.io.figures.save_figure`).
"""

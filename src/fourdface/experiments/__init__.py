"""The experiments of thesis chapter 7 and the tables they produce.

- :mod:`~fourdface.experiments.smiles`: the smile table and FC -> BC interactions (3.4, 6.5.2)
- :mod:`~fourdface.experiments.features`: a smile's b-vectors and polynomial features (6.4)
- :mod:`~fourdface.experiments.classify`: nu-SVM leave-one-subject-out, nested selection (7.3)
- :mod:`~fourdface.experiments.exp1` .. :mod:`~fourdface.experiments.exp4`: experiments 1-4
- :mod:`~fourdface.experiments.study`: perceptual-study design and ratings analysis (7.4-7.8)
- :mod:`~fourdface.experiments.tables`: Table 7.1

The file-to-file entry points of the workflow's rules are :mod:`fourdface.stages.experiments`.
"""

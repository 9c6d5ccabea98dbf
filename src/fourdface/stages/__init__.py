"""File-to-file entry points of the workflow, one module per rule file of
``workflow/rules``: each reads a stage's inputs from the work tree, calls the domain
packages (which take and return arrays and typed objects only) and writes its outputs."""

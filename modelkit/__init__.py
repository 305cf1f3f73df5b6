"""The ground floor of the models: what every model of plant/ and controllers/ is built on.

``modelkit.schema``: the variable table shape (:class:`~modelkit.schema.Var`), the FMI type rule
and the parameter checks, in Python; ``modelkit/c/``: the C model contract (``mk_model.h``) and its
helpers (``mk_model.c``) for the C twins.  Nothing here knows FMI, quadrotors or the packages
above it (plant/, controllers/, fmus/, quadfmu/).
"""

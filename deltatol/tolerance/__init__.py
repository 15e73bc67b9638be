"""What deviates and where: tolerance specifications (:mod:`.spec`, from :mod:`.bounds`,
:mod:`.items` and :mod:`.toml_file`), workspaces, variants."""

from deltatol import _moved

__getattr__ = _moved.old_names(__name__, "spec")  # the names of the 0.1 module, deprecated

"""What deviates and where: tolerance specifications (:mod:`.spec`, from :mod:`.bounds`,
:mod:`.items` and :mod:`.toml_file`), workspaces, variants."""

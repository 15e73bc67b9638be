"""What deviates and where: tolerance specifications, workspaces, variants."""

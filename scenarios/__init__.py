"""The shipped scenarios (data package: the YAML files beside this module)."""

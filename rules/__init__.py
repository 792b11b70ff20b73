"""The shipped rule sets (data package: the YAML files beside this module)."""

"""Analysis tools over recorded bags (``hil gnss-ins``)."""

"""Hardware application: read a design from a study, write build sheets, measure the transfer gap."""

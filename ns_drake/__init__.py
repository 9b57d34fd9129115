"""ns_drake: null-space divided compliant control in Drake."""

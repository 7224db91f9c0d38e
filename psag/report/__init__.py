"""The report stage: one static page (reports/index.html) over whatever the other stages wrote."""

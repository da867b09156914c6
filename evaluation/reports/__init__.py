"""One module per report; each exposes ``run(cfg) -> Path`` (the Markdown file it wrote)."""

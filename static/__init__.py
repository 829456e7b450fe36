"""The landing page's HTML and CSS, installed as the data-only package ``app.static``."""

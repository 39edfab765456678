"""LIGGGHTS deck templates (Jinja2), installed as the package data of packcli.templates."""

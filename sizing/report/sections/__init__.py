"""The report's sections, one module each; :func:`sizing.report.build.compose` puts them in
order."""

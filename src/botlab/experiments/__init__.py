"""The report's experiments, each a pure procedure over a ``Robot``
(botlab.robot.protocol), one folder each: ``<name>/run.py`` runs it and
``<name>/section.py`` turns its results into the report's section (tables,
figures as data, metrics); nothing here plots or writes files.  ``registry.py``
lists every experiment of the lab once, in the report's order; ``lab.py`` runs it
on one robot into one report; ``maneuvers.py`` drives a distance or turns an
angle for all of them.  docs/lab.md describes each experiment."""

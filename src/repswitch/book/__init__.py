"""The book's tooling, kept apart from the science code: running the notebooks
(:mod:`.runner`), the results JSON they write (:mod:`.results`) and the pages generated from it
(:mod:`.pages`).  Reached through ``repswitch book ...`` (:mod:`repswitch.cli.book`) and ``make``;
every folder is passed explicitly, so an installed package works from any directory.
"""

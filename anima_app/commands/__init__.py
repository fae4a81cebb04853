"""The ``anima`` sub-commands other than ``bench`` (each: ``configure(parser)``, ``run(args)``)."""

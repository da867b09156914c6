"""The reliability suite (``python -m evaluation.reliability``, ``make reliability``): readers under corrupt and
hostile input, data generation and training killed and resumed, the planner on random problems. See
``evaluation/reliability/suite.py`` for the table it prints."""

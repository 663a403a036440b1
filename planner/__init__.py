"""The contact-sequence step planner on OMPL. Not built yet: see the planner issue."""

"""HIL test cases as files (docs/scenarios.md): the scenario schema (``schema``), the verdicts from a
recorded run (``verdict``), the summary, JSON and JUnit reports (``report``), the PNG of the key
traces (``trace_plot``) and the run as the bag holds it (``bag_run``), all without ROS;
``tools/scenario_graph.py`` starts and stops the nodes of one run, and ``tools/scenario.py`` is the
``nlg-scenario`` command line."""

"""lipschitz_ctl.estimation"""

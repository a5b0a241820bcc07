"""lipschitz_ctl.design"""

"""lipschitz_ctl.drivers"""

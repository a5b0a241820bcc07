"""lipschitz_ctl.controllers"""

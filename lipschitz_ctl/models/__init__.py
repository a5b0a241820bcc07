"""lipschitz_ctl.models"""

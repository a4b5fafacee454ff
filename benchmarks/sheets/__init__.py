"""Sheets and sub-cell-thin parts: do they show up, and do closed parts stay put?"""

//! Closed-loop identification (Section 2.1.3, Eqs. 2-5) and the identification campaign.

"""Two image axes and a wrong Jacobian estimate: the loop of eq. (12) with ``M = J Ĵ^-1`` a 2 x 2 matrix.

The paper's analysis (§III-B, Fig. 8) covers a real gain error ``delta`` on one axis; a real
estimate errs in scale and direction, ``M`` near ``s R(theta)``.

===========================================================  ==========================================
question                                                     where
===========================================================  ==========================================
the two-axis loop of both switch modes, affine in ``M``      :mod:`.loop`
the same loop run sample by sample                           :mod:`.simulate`
identical axes and one switch: SISO loops with gains λ(M)    :mod:`.complexgain`
which constant rotation destabilises a frozen mode?          :mod:`.complexgain`
the set ``|theta| <= theta_max``, ``s in [s_min, s_max]``    :mod:`.uncertainty`
is that set certified by (16)?  how far does it reach?       :mod:`.certificate`
the same by a multiplier of the complex-gain channel (KYP)   :mod:`.kyp`
one constant ``M`` under the common law's dwell times        :mod:`.dwell`
the largest such rotation, stored and re-checked             :mod:`.dwell`, :mod:`.stored`
a certified rotation map, stored and re-checked              :mod:`.maps`, :mod:`.stored`
per gain: certified and destabilising rotation, the region   :mod:`.maps`
===========================================================  ==========================================
"""

//! The CPU stages' unit of parallel work: runs of [`CHUNK`] consecutive particles (slots, in cell
//! order), so that a worker walks its particles' rows and per-particle arrays contiguously and
//! the step allocates nothing per particle. Results do not depend on the chunking: each
//! particle's sums run over its own row, in row order.

/// Particles per chunk: their state and rows (a few hundred kB) stay in a core's cache.
pub const CHUNK: usize = 256;

/// `data` cut into the rows of a CSR layout, one slice per row.
pub fn split_rows<'a, T>(mut data: &'a mut [T], row_start: &[u32]) -> Vec<&'a mut [T]> {
    let mut rows = Vec::with_capacity(row_start.len().saturating_sub(1));
    for w in row_start.windows(2) {
        let (row, rest) = data.split_at_mut((w[1] - w[0]) as usize);
        rows.push(row);
        data = rest;
    }
    rows
}

/// A slot array that parallel work writes at disjoint slots, each slot by one writer, without a
/// slice per writer (a pair's two slots lie in two rows); the caller bounds the slots (checked in
/// debug builds), once for all the arrays it writes at one slot.
pub struct DisjointSlots<'a, T> {
    data: *mut T,
    len: usize,
    _slots: std::marker::PhantomData<&'a mut [T]>,
}

// SAFETY: the writers' contract (one writer per slot, `write` and `read`) rules out data races.
unsafe impl<T: Send> Sync for DisjointSlots<'_, T> {}

impl<'a, T: Copy> DisjointSlots<'a, T> {
    pub fn new(slots: &'a mut [T]) -> Self {
        Self { data: slots.as_mut_ptr(), len: slots.len(), _slots: std::marker::PhantomData }
    }
    /// # Safety
    /// `k` is below the slots' length, and no other thread reads or writes slot `k` while these
    /// slots are shared.
    #[inline]
    pub unsafe fn write(&self, k: usize, value: T) {
        debug_assert!(k < self.len, "slot {k} of {}", self.len);
        unsafe { self.data.add(k).write(value) }
    }
    /// # Safety
    /// As for [`Self::write`].
    #[inline]
    pub unsafe fn read(&self, k: usize) -> T {
        debug_assert!(k < self.len, "slot {k} of {}", self.len);
        unsafe { self.data.add(k).read() }
    }
    /// A view that reads these slots, for work that reads what others wrote before.
    pub fn view(&self) -> SlotView<'a, T> {
        SlotView { data: self.data, len: self.len, _slots: std::marker::PhantomData }
    }
}

/// Read access to a slot array that parallel work may be writing elsewhere ([`DisjointSlots`]),
/// or to a plain slice.
#[derive(Clone, Copy)]
pub struct SlotView<'a, T> {
    data: *const T,
    len: usize,
    _slots: std::marker::PhantomData<&'a [T]>,
}

// SAFETY: the readers' contract (`get`) rules out data races.
unsafe impl<T: Sync> Sync for SlotView<'_, T> {}
unsafe impl<T: Sync> Send for SlotView<'_, T> {}

impl<'a, T: Copy> SlotView<'a, T> {
    pub fn of(slots: &'a [T]) -> Self {
        Self { data: slots.as_ptr(), len: slots.len(), _slots: std::marker::PhantomData }
    }
    pub fn len(&self) -> usize {
        self.len
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// # Safety
    /// `k` is below the length (checked in debug builds), and no thread writes slot `k` meanwhile.
    #[inline]
    pub unsafe fn get(&self, k: usize) -> T {
        debug_assert!(k < self.len, "slot {k} of {}", self.len);
        unsafe { self.data.add(k).read() }
    }
}
